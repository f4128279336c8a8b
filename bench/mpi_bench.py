#!/usr/bin/env python3
"""Sort-last parallel rendering (issue 16): strong scaling of octrender-mpi against
one process, memory and bricks per rank, and a model of compositing cost that
predicts 64 ranks from what is measured here.

Part 1, scaling. One volume (default: 4 GiB of synthetic vessels, 4096x4096x256,
generated and built into --work unless --octv names a file), rendered by
`octrender render` (one process, every core) and by `mpirun -np N octrender-mpi
render` for each N of --ranks (threads per rank: cores / N, at least 1), --runs
times each, interleaved, medians reported: wall per frame, each rank's render and
composite time, bytes sent, bricks loaded and peak RSS, and the image's largest
difference from the one-process image.

Part 2, compositing. A small volume rendered at several image sizes and rank counts
with both schedules: composite time, bytes and messages per rank per frame (from
--stats-json). A least-squares fit of composite time per rank to
    t = alpha * messages + beta * bytes + gamma * pixels composited
gives this machine's constants; with them, and with a network's (latency and
bandwidth given by --net-latency-us and --net-gbps), the model predicts both
schedules at 64 ranks from their message and byte counts:
    binary swap  log2 N messages, (1 - 1/N) I bytes, (1 - 1/N) I pixels, plus the gather;
    direct send  up to N - 1 messages, the rank's covered pixels outside its band
                 (measured here as a fraction of I against N, extrapolated as
                 c N^-2/3, the projected area of a box of 1/N of the volume), plus
                 the gather.
I = 16 bytes per pixel (float RGBA). The gather sends I/N from each rank to rank 0.

Not a test: it reports, it asserts nothing. On this 2-core machine N > 2 ranks share
cores, so the scaling figure is a floor, not a prediction.

Usage: bench/mpi_bench.py [--build build] [--work DIR] [--octv FILE] [--ranks 1,2,4]
       [--runs 3] [--frames 4] [--size 1024x1024] [--json FILE]
"""
from benchlib import build_type, git_rev, machine
import argparse
import datetime
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")


def sh(cmd, **kw):
    return subprocess.run(cmd, check=True, env=ENV, **kw)


def peak_rss_mib(cmd):
    """Runs cmd under /usr/bin/time -v: (wall seconds, peak RSS MiB of the largest process)."""
    t = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd, env=ENV, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{p.stderr[-2000:]}")
    rss = 0
    for line in p.stderr.splitlines():
        if "Maximum resident set size" in line:
            rss = int(line.split(":")[1]) / 1024
    return time.perf_counter() - t, rss


def render_one(bin_dir, octv, out, args, stats):
    cmd = [f"{bin_dir}/octrender", "render", octv, "-o", out, "-f", "-q",
           "--stats-json", stats] + args
    wall, rss = peak_rss_mib(cmd)
    return wall, rss, json.load(open(stats))


def render_mpi(bin_dir, octv, out, ranks, args, stats, composite="auto"):
    cmd = ["mpirun", "--oversubscribe", "--bind-to", "none", "-np", str(ranks),
           f"{bin_dir}/octrender-mpi", "render", octv, "-o", out, "-f", "-q",
           "--stats-json", stats, "--composite", composite] + args
    wall, _ = peak_rss_mib(cmd)
    return wall, json.load(open(stats))


def max_diff(bin_dir, a, b, frames):
    """The largest per-channel difference over the frames of two turntables
    (OUT_0000.exr, ...)."""
    worst = None
    for f in range(frames):
        fa, fb = (x.replace(".exr", f"_{f:04d}.exr") if frames > 1 else x for x in (a, b))
        p = subprocess.run([f"{bin_dir}/octrender", "compare", fa, fb, "--json"],
                           capture_output=True, text=True, env=ENV)
        if p.returncode != 0:
            sys.exit(f"octrender compare {fa} {fb} failed: {p.stdout}{p.stderr}")
        d = json.loads(p.stdout)["max_abs"]
        worst = d if worst is None else max(worst, d)
    return worst


def scaling(a, bin_dir, octv, work):
    cores = os.cpu_count() or 1
    base = ["--size", a.size, "--frames", str(a.frames), "--preset", a.preset, "--lod", a.lod]
    rows = {"one": []}
    for n in a.ranks:
        rows[n] = []
    for r in range(a.runs):
        order = ["one"] + a.ranks
        if r % 2:
            order.reverse()
        for who in order:
            out = os.path.join(work, f"scale_{who}.exr")
            st = os.path.join(work, f"scale_{who}.json")
            if who == "one":
                sh(["sync"])
                wall, rss, j = render_one(bin_dir, octv, out, base + ["-j", str(cores)], st)
                rows["one"].append({"wall": wall, "rss": rss, "json": j})
            else:
                threads = max(1, cores // who)
                wall, j = render_mpi(bin_dir, octv, out, who, base + ["-j", str(threads)], st)
                rows[who].append({"wall": wall, "json": j})
    # The last run of each against the last one-process run (the same frames).
    for n in a.ranks:
        rows[n][-1]["diff"] = max_diff(bin_dir, os.path.join(work, "scale_one.exr"),
                                       os.path.join(work, f"scale_{n}.exr"), a.frames)
    return rows


def summarise_scaling(rows):
    one = rows["one"]
    per_frame = lambda j: 1e-3 * j["frames_wall_ms"] / max(1, len(j["frames"]))
    base = statistics.median(per_frame(x["json"]) for x in one)
    base_rss = statistics.median(x["rss"] for x in one)
    base_bricks = statistics.median(sum(f.get("bricks_loaded", 0) for f in x["json"]["frames"])
                                    for x in one)
    out = {"one_process": {"frame_ms": 1e3 * base, "peak_rss_mib": base_rss,
                           "bricks_loaded": base_bricks}}
    print(f"\none process: {1e3 * base:.0f} ms a frame, peak RSS {base_rss:.0f} MiB, "
          f"{base_bricks:.0f} bricks loaded")
    for n, runs in rows.items():
        if n == "one":
            continue
        fr = statistics.median(per_frame(x["json"]) for x in runs)
        rss = [statistics.median(x["json"]["per_rank"][k]["peak_rss_mib"] for x in runs)
               for k in range(n)]
        bricks = [statistics.median(x["json"]["per_rank"][k]["bricks_loaded"] for x in runs)
                  for k in range(n)]
        comp = [statistics.median(x["json"]["per_rank"][k]["composite_ms"] for x in runs)
                for k in range(n)]
        rend = [statistics.median(x["json"]["per_rank"][k]["render_ms"] for x in runs)
                for k in range(n)]
        sent = [statistics.median(x["json"]["per_rank"][k]["bytes_sent"] for x in runs)
                for k in range(n)]
        diffs = [x["diff"] for x in runs if x.get("diff") is not None]
        out[str(n)] = {"frame_ms": 1e3 * fr, "speedup": base / fr, "render_ms": rend,
                       "composite_ms": comp, "bytes_sent": sent, "peak_rss_mib": rss,
                       "bricks_loaded": bricks, "imbalance": runs[-1]["json"]["imbalance"],
                       "max_abs_vs_one_process": max(diffs) if diffs else None}
        print(f"{n} ranks: {1e3 * fr:.0f} ms a frame (x{base / fr:.2f} of one process); "
              f"render per rank {', '.join(f'{v:.0f}' for v in rend)} ms; composite "
              f"{', '.join(f'{v:.1f}' for v in comp)} ms; sent "
              f"{', '.join(f'{v / 1e6:.2f}' for v in sent)} MB; peak RSS "
              f"{', '.join(f'{v:.0f}' for v in rss)} MiB (one process {base_rss:.0f}); bricks "
              f"{', '.join(f'{v:.0f}' for v in bricks)} (one process {base_bricks:.0f}); "
              f"imbalance {runs[-1]['json']['imbalance']}; max diff "
              f"{max(diffs) if diffs else '?'}")
    return out


def compositing(a, bin_dir, work):
    raw = os.path.join(work, "knot.raw")
    octv = os.path.join(work, "knot.octv")
    if not os.path.exists(octv):
        sh([f"{bin_dir}/octsample", "knot", "--dims", "128,128,128", "-o", raw, "-q", "-f"])
        sh([f"{bin_dir}/octbuild", raw, "--dims", "128,128,128", "--type", "uint8", "-o", octv,
            "-q", "--force"])
    samples = []
    for size in (256, 512, 1024, 2048):
        for n in (2, 4, 8):
            for sched in ("direct-send", "binary-swap"):
                st = os.path.join(work, "comp.json")
                ms, by, msg, px = [], [], [], []
                for _ in range(a.runs):
                    # A frame's steady cost: runs of 2 and 10 frames, the difference
                    # per frame (the first frames touch fresh buffers and MPI's
                    # shared-memory segments: a page fault per 4 KiB on this VM).
                    per = {}
                    for frames in (2, 10):
                        _, j = render_mpi(bin_dir, octv, os.path.join(work, "comp.png"), n,
                                          ["--size", f"{size}x{size}", "--frames", str(frames),
                                           "-j", "1"], st, sched)
                        per[frames] = statistics.mean(p["composite_ms"] for p in j["per_rank"])
                    pr = j["per_rank"]
                    ms.append(max(0.0, (10 * per[10] - 2 * per[2]) / 8))
                    by.append(statistics.mean(p["bytes_sent"] for p in pr))
                    msg.append(statistics.mean(p["messages"] for p in pr))
                    px.append(statistics.mean(p["pixels_composited"] for p in pr))
                s = {"size": size, "ranks": n, "schedule": sched, "composite_ms": statistics.median(ms),
                     "bytes_per_rank": statistics.median(by), "messages_per_rank": statistics.median(msg),
                     "pixels_per_rank": statistics.median(px)}
                samples.append(s)
                print(f"composite {size}^2, {n} ranks, {sched}: {s['composite_ms']:.2f} ms, "
                      f"{s['bytes_per_rank'] / 1e6:.2f} MB and {s['messages_per_rank']:.1f} "
                      f"messages per rank, {s['pixels_per_rank']:.0f} pixels composited")
    return samples


def fit_and_predict(samples, a):
    import numpy as np
    # Only runs with no more ranks than cores: a rank sharing a core waits for its
    # peer's time slice, which no network model holds.
    fit = [s for s in samples if s["ranks"] <= (os.cpu_count() or 1)]
    # Direct send also scans the whole image for its covered rectangle: a cost per
    # image pixel, whatever N. Shared-memory latency (about a microsecond) is below
    # what these runs resolve, so this machine's per-message cost is taken as 0.
    A = np.array([[s["bytes_per_rank"], s["pixels_per_rank"],
                   s["size"] ** 2 if s["schedule"] == "direct-send" else 0.0] for s in fit])
    t = np.array([s["composite_ms"] * 1e-3 for s in fit])
    # Non-negative least squares over the column subsets (bytes and pixels are
    # nearly collinear, so an unconstrained fit gives one of them a negative cost).
    best, coef = None, np.zeros(3)
    for mask in range(1, 8):
        cols = [k for k in range(3) if mask >> k & 1]
        x, *_ = np.linalg.lstsq(A[:, cols], t, rcond=None)
        if (x < 0).any():
            continue
        full = np.zeros(3)
        full[cols] = x
        r = float(np.sum((A @ full - t) ** 2))
        if best is None or r < best:
            best, coef = r, full
    alpha, (beta, gamma, delta) = 0.0, coef
    for s in fit:
        s["model_ms"] = 1e3 * (beta * s["bytes_per_rank"] + gamma * s["pixels_per_rank"] +
                               (delta * s["size"] ** 2 if s["schedule"] == "direct-send" else 0))
    print(f"\nfit on {len(fit)} runs of at most {os.cpu_count()} ranks: {beta * 1e9:.3f} ns a byte "
          f"({1 / beta / 1e9 if beta else float('inf'):.2f} GB/s), {gamma * 1e9:.2f} ns a pixel "
          f"composited, {delta * 1e9:.2f} ns an image pixel scanned (direct send)")
    for s in fit:
        print(f"  {s['size']}^2 {s['ranks']} ranks {s['schedule']}: measured {s['composite_ms']:.2f} ms, "
              f"model {s['model_ms']:.2f} ms")
    # Direct send's covered fraction of the image outside a rank's band, against N.
    ds = [s for s in samples if s["schedule"] == "direct-send"]
    # Pieces sent, as a fraction of the image: the bytes less the average gather
    # (every rank but 0 sends its band, 1/N of the image, to rank 0).
    ks = [s["bytes_per_rank"] / (16 * s["size"] ** 2) - (s["ranks"] - 1) / s["ranks"] ** 2
          for s in ds]
    cover = [max(k, 1e-6) * s["ranks"] ** (2 / 3) for k, s in zip(ks, ds)]
    c = statistics.median(cover)
    predictions = []
    for n in (8, 16, 64, 256):
        for size in (256, 1024, 4096):
            image = 16 * size * size
            gather = image / n
            bs = {"messages": math.ceil(math.log2(n)) + 1, "scan": 0,
                  "bytes": image * (1 - 1 / n) + gather, "pixels": size * size * (1 - 1 / n)}
            dsent = min(image * (1 - 1 / n), c * n ** (-2 / 3) * image)
            ds_ = {"messages": n, "bytes": dsent + gather, "scan": size * size,
                   "pixels": min(size * size, (c * n ** (-2 / 3) + 1 / n) * size * size)}
            for name, m in (("binary-swap", bs), ("direct-send", ds_)):
                work = gamma * m["pixels"] + delta * m["scan"]
                here = alpha * m["messages"] + beta * m["bytes"] + work
                net = a.net_latency_us * 1e-6 * m["messages"] + m["bytes"] / (a.net_gbps * 1e9 / 8) + work
                predictions.append({"ranks": n, "size": size, "schedule": name,
                                    "messages": m["messages"], "bytes_per_rank": m["bytes"],
                                    "ms_this_machine": 1e3 * here, "ms_network": 1e3 * net})
    print(f"direct send: a rank covers c N^-2/3 of the image outside its band, c = {c:.3f}")
    print(f"\npredicted compositing per frame and rank (network: {a.net_latency_us} us, "
          f"{a.net_gbps} Gb/s):")
    for p in predictions:
        print(f"  {p['ranks']:3d} ranks {p['size']:5d}^2 {p['schedule']:12s} {p['messages']:3.0f} msgs "
              f"{p['bytes_per_rank'] / 1e6:8.2f} MB: {p['ms_this_machine']:8.2f} ms here, "
              f"{p['ms_network']:8.2f} ms on the network")
    return {"alpha_s_per_message": alpha, "beta_s_per_byte": beta, "gamma_s_per_pixel": gamma,
            "delta_s_per_scanned_pixel": delta,
            "direct_send_cover_c": c, "network": {"latency_us": a.net_latency_us, "gbps": a.net_gbps},
            "predictions": predictions}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", default=os.path.join(ROOT, "build"))
    p.add_argument("--work", default=None, help="folder for generated volumes (default: a temp dir)")
    p.add_argument("--octv", default=None, help="render this file instead of the 4 GiB vessels")
    p.add_argument("--vessels", default="4096,4096,256", help="dims of the generated vessels")
    p.add_argument("--ranks", default="1,2,4")
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--frames", type=int, default=4)
    p.add_argument("--size", default="1024x1024")
    p.add_argument("--preset", default="surface")
    p.add_argument("--lod", default="0", help="level drawn in the scaling runs (default 0: full resolution)")
    p.add_argument("--net-latency-us", type=float, default=2.0)
    p.add_argument("--net-gbps", type=float, default=100.0)
    p.add_argument("--skip-scaling", action="store_true")
    p.add_argument("--skip-compositing", action="store_true")
    p.add_argument("--json", default=None)
    p.add_argument("--model-only", default=None, metavar="JSON",
                   help="recompute the model from a saved run's compositing samples (updates it)")
    a = p.parse_args()
    if a.model_only:
        saved = json.load(open(a.model_only))
        saved["model"] = fit_and_predict(saved["compositing"], a)
        with open(a.model_only, "w") as f:
            json.dump(saved, f, indent=2)
        return
    a.ranks = [int(x) for x in a.ranks.split(",")]
    bin_dir = os.path.join(a.build, "bin")
    work = a.work or tempfile.mkdtemp(prefix="mpi_bench_")
    os.makedirs(work, exist_ok=True)
    print(f"machine: {machine()}; build {build_type(a.build)}; revision {git_rev(ROOT)}")
    result = {}
    if a.json and os.path.exists(a.json) and (a.skip_scaling or a.skip_compositing):
        result = json.load(open(a.json))  # keep the part not rerun
    result.update({"machine": machine(), "build_type": build_type(a.build),
                   "revision": git_rev(ROOT),
                   "date": datetime.datetime.now().isoformat(timespec="seconds")})
    if not a.skip_scaling:
        octv = a.octv
        if not octv:
            octv = os.path.join(work, "vessels.octv")
            if not os.path.exists(octv):
                raw = os.path.join(work, "vessels.raw")
                print(f"generating vessels {a.vessels} and building {octv} ...")
                sh([f"{bin_dir}/octsample", "vessels", "--dims", a.vessels, "-o", raw, "-q", "-f"])
                sh([f"{bin_dir}/octbuild", raw, "--dims", a.vessels, "--type", "uint8", "-o", octv,
                    "-q", "--force"])
                os.remove(raw)
        result["scaling"] = summarise_scaling(scaling(a, bin_dir, octv, work))
        result["scaling_input"] = octv
    if not a.skip_compositing:
        samples = compositing(a, bin_dir, work)
        result["compositing"] = samples
        result["model"] = fit_and_predict(samples, a)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=2)
        print(f"\nwrote {a.json}")


if __name__ == "__main__":
    main()

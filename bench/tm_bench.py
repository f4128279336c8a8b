#!/usr/bin/env python3
"""octrender texture-mapping benchmark: Z-plane templates (tm) against plane/box
intersection per plane (tm-brute), and texture residency under a budget.

Per dataset (ch2 with preset surface, the synthetic knot 256^3), at 512x512 (the
paper's TM size): an orbit of N frames (default 9 over 360 degrees at elevation 20)
rendered by tm and by tm-brute with unlimited texture memory, and by tm under a
4 MB budget. Frame 0 classifies and uploads every texture (and Mesa compiles its
shaders), so the medians are over frames 1..N-1: wall, template building, pasting,
binding and blending (GL to glFinish, uploads excluded), uploads; per frame binds,
uploads and evictions. Reports the template speedup on pasting (tm-brute pasting /
tm pasting) and in total (tm-brute wall / tm wall), as in the paper's Table 2, and
one frame's error against the reference raycaster (unshaded and shaded).

GL here is Mesa's llvmpipe: rasterization runs on the CPU (its threads = --threads),
so binding and blending cost what CPU rasterization costs, not what a GPU would.

Usage: bench/tm_bench.py [--build build] [--work DIR] [--frames 9] [--size 512]
       [--datasets ch2,knot] [--threads 2] [--budget-mb 4]
Not a test: it reports, it asserts nothing.
"""
from benchlib import build_type, force_flag, full_resolution, git_rev, machine, run
from rc_bench import prepare
import argparse
import csv
import json
import os
import shutil
import statistics
import sys
import tempfile
import time

CASES = {"ch2": "surface", "knot": "surface"}


def render(octrender, octv, preset, args, work, tag, method, extra):
    out = os.path.join(work, "images", f"{tag}_{method}{'_budget' if '--texture-memory' in extra else ''}.png")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    stats = out[:-4] + ".json"
    cmd = [octrender, "render", octv, "-o", out, "--method", method, "--preset", preset,
           "--size", f"{args.size}x{args.size}", "--azimuth", "30", "--elevation", "20",
           "--frames", str(args.frames), "--orbit", "360", "--threads", str(args.threads),
           "--stats-json", stats, "-q"] + full_resolution(octrender) + extra + force_flag(octrender, "render")
    run(cmd)
    with open(stats) as f:
        j = json.load(f)
    frames = j["frames"][1:] or j["frames"]

    def med(key):
        return statistics.median(fr[key] for fr in frames)

    return {k: med(k) for k in ("wall_ms", "template_ms", "pasting_ms", "bind_blend_ms", "upload_ms",
                                "binds", "uploads", "evictions", "polygons", "resident_bytes")} | {
        "first_frame_ms": j["frames"][0]["wall_ms"], "classify_ms": j["frames"][0]["classify_ms"],
        "blocks": j["blocks"], "texture_mib": j["texture_bytes"] / 2**20,
        "peak_rss_mib": j["peak_rss_mib"], "command": " ".join(cmd)}


def accuracy(octrender, octv, preset, args, work, tag):
    out = {}
    for shading in ("unshaded", "shaded"):
        stats = os.path.join(work, f"acc_{tag}_{shading}.json")
        cmd = [octrender, "render", octv, "-o", os.path.join(work, "images", f"{tag}_acc_{shading}.png"),
               "--method", "tm", "--preset", preset, "--size", f"{args.size}x{args.size}",
               "--azimuth", "30", "--elevation", "20", "--compare-reference", "--threads",
               str(args.threads), "--stats-json", stats, "-q"] + (["--no-shading"] if shading == "unshaded" else []) + \
            force_flag(octrender, "render")
        run(cmd)
        with open(stats) as f:
            fr = json.load(f)["frames"][0]
        out[shading] = (fr["reference_psnr_db"], fr["reference_ssim"])
    return out


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", default=os.path.join(root, "build"))
    ap.add_argument("--work", default=None)
    ap.add_argument("--frames", type=int, default=9)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--datasets", default="ch2,knot")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--budget-mb", type=float, default=4.0)
    args = ap.parse_args()
    if args.frames < 2:
        sys.exit("tm_bench: --frames must be at least 2 (frame 0 is set-up)")
    bindir = os.path.join(args.build, "bin")
    if not os.path.exists(os.path.join(bindir, "octrender")):
        sys.exit(f"tm_bench: {bindir}/octrender is missing: build first")
    work = args.work or tempfile.mkdtemp(prefix="tm-bench-")
    os.makedirs(work, exist_ok=True)
    snapshot = os.path.join(work, "bin")
    os.makedirs(snapshot, exist_ok=True)
    for tool in ("octbuild", "octrender", "octsample"):
        shutil.copy2(os.path.join(bindir, tool), os.path.join(snapshot, tool))
    octrender = os.path.join(snapshot, "octrender")

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    print(f"# octrender TM benchmark\nmachine: {machine()}\nbuild: {build_type(args.build)}, "
          f"commit {git_rev(root)}\nwork: {work}\n{args.size}x{args.size}, {args.frames} frames "
          f"(medians over frames 1..{args.frames - 1}), {args.threads} threads\n")
    rows = []
    for name in [d.strip() for d in args.datasets.split(",") if d.strip()]:
        if name not in CASES:
            sys.exit(f"tm_bench: unknown dataset '{name}' (expected some of {', '.join(CASES)})")
        octv = prepare(name, snapshot, work, log)
        if octv is None:
            log(f"(skipping {name}: input missing)")
            continue
        preset = CASES[name]
        t = time.time()
        tm = render(octrender, octv, preset, args, work, name, "tm", [])
        brute = render(octrender, octv, preset, args, work, name, "tm-brute", [])
        budget = render(octrender, octv, preset, args, work, name, "tm",
                        ["--texture-memory", str(args.budget_mb)])
        acc = accuracy(octrender, octv, preset, args, work, name)
        log(f"({name}: {time.time() - t:.0f} s)")
        rows.append((name, tm, brute, budget, acc))

    print("## Table 2 on this machine: median ms per frame (unlimited texture memory)\n")
    print("| dataset | blocks | polygons | method | wall | template | pasting | binding+blending "
          "| upload | pasting speedup | total speedup |")
    print("| --- | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name, tm, brute, _, _ in rows:
        for label, r in (("tm", tm), ("tm-brute", brute)):
            sp = (f"{brute['pasting_ms'] / tm['pasting_ms']:.1f}x" if label == "tm" and tm["pasting_ms"] > 0 else "")
            tot = f"{brute['wall_ms'] / tm['wall_ms']:.2f}x" if label == "tm" else ""
            print(f"| {name} | {r['blocks']} | {r['polygons']:.0f} | {label} | {r['wall_ms']:.1f} | "
                  f"{r['template_ms']:.3f} | {r['pasting_ms']:.2f} | {r['bind_blend_ms']:.1f} | "
                  f"{r['upload_ms']:.2f} | {sp} | {tot} |")
    print(f"\n## Texture residency: tm, unlimited against a {args.budget_mb:g} MB budget (per frame, medians)\n")
    print("| dataset | textures MiB | budget | wall ms | binds | uploads | evictions | upload ms | resident MiB |")
    print("| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name, tm, _, budget, _ in rows:
        for label, r in (("unlimited", tm), (f"{args.budget_mb:g} MB", budget)):
            print(f"| {name} | {r['texture_mib']:.1f} | {label} | {r['wall_ms']:.1f} | {r['binds']:.0f} | "
                  f"{r['uploads']:.0f} | {r['evictions']:.0f} | {r['upload_ms']:.1f} | "
                  f"{r['resident_bytes'] / 2**20:.1f} |")
    print("\n## First frame (classification, all uploads, shader compilation) and accuracy\n")
    print("| dataset | first frame ms | classification ms | PSNR / SSIM unshaded | PSNR / SSIM shaded |")
    print("| --- | ---: | ---: | --- | --- |")
    for name, tm, _, _, acc in rows:
        print(f"| {name} | {tm['first_frame_ms']:.0f} | {tm['classify_ms']:.0f} | "
              f"{acc['unshaded'][0]:.1f} dB / {acc['unshaded'][1]:.4f} | "
              f"{acc['shaded'][0]:.1f} dB / {acc['shaded'][1]:.4f} |")
    path = os.path.join(work, "tm_bench.csv")
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["dataset", "run", "wall_ms", "template_ms", "pasting_ms", "bind_blend_ms", "upload_ms",
                    "binds", "uploads", "evictions", "command"])
        for name, tm, brute, budget, _ in rows:
            for label, r in (("tm", tm), ("tm-brute", brute), ("tm-budget", budget)):
                w.writerow([name, label] + [r[k] for k in ("wall_ms", "template_ms", "pasting_ms",
                                                           "bind_blend_ms", "upload_ms", "binds", "uploads",
                                                           "evictions", "command")])
    print(f"\nCSV: {path}")


if __name__ == "__main__":
    main()

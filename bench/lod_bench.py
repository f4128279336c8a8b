#!/usr/bin/python3
"""Levels of detail (issue 13): what the resolution pyramid buys and costs.

Cases (--cases, comma-separated; sizes are those of a full run):
  vessels  synthetic vessels 2048x2048x1024 uint8 (4 GiB, --seed 7), built with
           --range surface=76:255, drawn with --preset surface.
  vessels-max  the same, built with --reduce max (coarser levels keep thin tubes).
  dense    Marschner-Lobb 1600^3 uint8 (3.8 GiB, dense), built with
           --range ramp=0:255, drawn with --preset ramp --no-shading.

Per case, octbuild with the pyramid (--levels auto, the default) against without
(--levels 1), interleaved run by run (--build-runs, default 2): file size (target: at most 15% more) and
throughput (input bytes over the process's wall time; target: at least 80%).

Per case and image size (--sizes, default 512,1024), octrender --lod auto (the
default) against --lod 0, interleaved run by run, medians of --runs:
  first frame      the process's wall time of a one-frame run (what a user waits for)
  progressive      --lod auto --progressive: time from the process's start until the
                   output image first exists (it is written atomically, so it exists
                   whole; polled every 2 ms); target: within 1 s
  later frames     a turntable of --frames (default 4) over 40 degrees: the median of
                   frames 1.. wall_ms; target: --lod auto at least 4x faster at 512x512
  bytes            decompressed per frame: frame 0, and the median of the later ones
  error            RMSE of the --lod auto image against the --lod 0 image, and of both
                   against the ground truth: for vessels the reference raycaster at
                   --truth-step (default 0.25) with no early termination and exact
                   shading; for dense the analytic Marschner-Lobb function
                   (octsample truth) at the same step; each with one ray per pixel and
                   with 2x2 per pixel, box-filtered (--truth-supersample: what a pixel
                   shows, structures thinner than it included). Truths are made for
                   --truth-sizes (default 512: at 1024 they take minutes each).

Inputs (raw volumes, .octv files, truths) are kept in --work (default
/tmp/octvol-lod-bench-USER) and reused; results go to --out (default
bench/results/lod-YYYYmmdd-HHMMSS): lod_bench.json (machine, build, every run),
lod_bench_runs.csv and lod_bench_summary.csv.

Examples:
  bench/lod_bench.py --quick                  # vessels 512x512x256, ML 256^3, 256 and 512
  bench/lod_bench.py --cases vessels --runs 3
  bench/lod_bench.py                          # everything (see bench/README.md for times)

Not a test: targets are printed beside the figures, never asserted.
"""
from benchlib import build_type, force_flag, git_rev, keep_alpha, machine, run
import argparse
import csv
import datetime
import getpass
import json
import os
import resource
import statistics
import subprocess
import sys
import time

CASES = {
    "vessels": {"kind": "vessels", "dims": (2048, 2048, 1024), "quick": (512, 512, 256),
                "sample": ["--seed", "7"], "range": "surface=76:255", "preset": "surface",
                "shading": True},
    # The same vessels with --reduce max: thin bright tubes under a surface threshold
    # fade from a mean-reduced level (a one-voxel vessel averages with background).
    "vessels-max": {"kind": "vessels", "dims": (2048, 2048, 1024), "quick": (512, 512, 256),
                    "sample": ["--seed", "7"], "range": "surface=76:255", "preset": "surface",
                    "shading": True, "raw_of": "vessels", "reduce": "max"},
    "dense": {"kind": "marschner-lobb", "dims": (1600, 1600, 1600), "quick": (256, 256, 256),
              "sample": [], "range": "ramp=0:255", "preset": "ramp", "shading": False},
}
VIEW = ["--azimuth", "30", "--elevation", "20"]


def median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def timed(cmd):
    """Runs cmd; returns (wall seconds, child peak RSS MiB)."""
    t = time.monotonic()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.monotonic() - t
    err = p.stderr.read()
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"lod_bench: failed ({os.waitstatus_to_exitcode(status)}): {' '.join(cmd)}\n{err}")
    return wall, usage.ru_maxrss / 1024.0


class Bench:
    def __init__(self, args):
        self.args = args
        self.bin = os.path.join(args.build, "bin")
        self.octbuild = os.path.join(self.bin, "octbuild")
        self.octrender = os.path.join(self.bin, "octrender")
        self.octsample = os.path.join(self.bin, "octsample")
        self.work = args.work
        os.makedirs(self.work, exist_ok=True)
        os.makedirs(args.out, exist_ok=True)
        self.runs, self.summary = [], []
        self.threads = ["--threads", str(args.threads)]

    def log(self, msg):
        print(f"[{datetime.datetime.now():%H:%M:%S}] {msg}", file=sys.stderr, flush=True)

    # ---- inputs and builds -----------------------------------------------------------

    def raw(self, name):
        c = CASES[name]
        dims = c["quick"] if self.args.quick else c["dims"]
        path = os.path.join(self.work, f"{c.get('raw_of', name)}_{'x'.join(map(str, dims))}.raw")
        if not os.path.exists(path):
            self.log(f"generating {path}")
            tmp = path[:-4] + ".tmp.raw"
            run([self.octsample, c["kind"], "-o", tmp, "--dims", ",".join(map(str, dims)), "-q"] +
                c["sample"] + force_flag(self.octsample))
            os.replace(tmp, path)
        return path, dims

    def builds(self, name):
        """Both files, octbuild timed runs times each, interleaved."""
        c = CASES[name]
        raw, dims = self.raw(name)
        if self.args.no_build:
            octv = os.path.join(self.work, f"{name}_levelsauto.octv")
            if not os.path.exists(octv):
                sys.exit(f"lod_bench: --no-build: {octv} is missing (run once without it)")
            return octv, dims
        files = {}
        for run_i in range(self.args.build_runs):
            for levels in ("auto", "1"):
                octv = os.path.join(self.work, f"{name}_levels{levels}.octv")
                stats = os.path.join(self.work, f"build_{name}_{levels}.json")
                cmd = [self.octbuild, raw, "--dims", ",".join(map(str, dims)), "-o", octv, "--force",
                       "-q", "--range", c["range"], "--levels", levels, "--stats-json", stats,
                       "--reduce", c.get("reduce", "mean")] + self.threads
                wall, rss = timed(cmd)
                with open(stats) as f:
                    j = json.load(f)
                rec = {"case": name, "what": "octbuild", "levels": levels, "run": run_i, "wall_s": wall,
                       "rss_mib": rss, "file_bytes": j["file_bytes"], "input_bytes": j["input_bytes"],
                       "mb_per_s": j["input_bytes"] / 1e6 / wall, "seconds": j["seconds"],
                       "command": " ".join(cmd)}
                self.runs.append(rec)
                files[levels] = octv
                self.log(f"octbuild {name} --levels {levels}: {wall:.1f} s, "
                         f"{j['file_bytes'] / 2**20:.1f} MiB")
        with_, without = ([r for r in self.runs if r["case"] == name and r["what"] == "octbuild"
                           and r["levels"] == lv] for lv in ("auto", "1"))
        size_ratio = with_[-1]["file_bytes"] / without[-1]["file_bytes"]
        rate = median(r["mb_per_s"] for r in with_) / median(r["mb_per_s"] for r in without)
        self.summary += [
            {"case": name, "size": "", "figure": "file bytes, levels / none",
             "auto": with_[-1]["file_bytes"], "lod0": without[-1]["file_bytes"], "ratio": size_ratio,
             "target": "<= 1.15", "met": size_ratio <= 1.15},
            {"case": name, "size": "", "figure": "octbuild MB/s, levels / none",
             "auto": median(r["mb_per_s"] for r in with_), "lod0": median(r["mb_per_s"] for r in without),
             "ratio": rate, "target": ">= 0.80", "met": rate >= 0.8},
        ]
        return files["auto"], dims

    def truth(self, name, octv, dims, size, supersample):
        c = CASES[name]
        path = os.path.join(self.work, f"truth_{c.get('raw_of', name)}_{'x'.join(map(str, dims))}_{size}"
                                       f"_s{self.args.truth_step:g}_ss{supersample}.exr")
        if os.path.exists(path):
            return path
        self.log(f"ground truth {name} {size}")
        shade = [] if c["shading"] else ["--no-shading"]
        if c["kind"] == "marschner-lobb":
            cmd = [self.octsample, "truth", "marschner-lobb", "-o", path + ".tmp.exr",
                   "--dims", ",".join(map(str, dims)), "--size", f"{size}x{size}",
                   "--step", f"{self.args.truth_step:g}", "--supersample", str(supersample),
                   "--preset", c["preset"], "-q"] + VIEW + shade + force_flag(self.octsample, "truth")
        else:
            cmd = [self.octrender, "render", octv, "-o", path + ".tmp.exr", "--method", "reference",
                   "--lod", "0", "--preset", c["preset"], "--size", f"{size}x{size}",
                   "--step", f"{self.args.truth_step:g}", "--supersample", str(supersample),
                   "--no-early-termination", "-q"] + \
                  self.threads + VIEW + (["--exact-shading"] if c["shading"] else shade) + \
                  force_flag(self.octrender, "render") + keep_alpha(self.octrender)
        t = time.monotonic()
        run(cmd)
        os.replace(path + ".tmp.exr", path)
        self.log(f"ground truth {name} {size}: {time.monotonic() - t:.0f} s")
        return path

    # ---- renders -----------------------------------------------------------------------

    def render(self, name, octv, size, lod, frames, run_i, tag):
        c = CASES[name]
        img = os.path.join(self.work, "images", f"{name}_{size}_{lod}_{tag}.png")
        os.makedirs(os.path.dirname(img), exist_ok=True)
        stats = img[:-4] + ".json"
        cmd = [self.octrender, "render", octv, "-o", img, "--preset", c["preset"], "--lod", lod,
               "--size", f"{size}x{size}", "--frames", str(frames), "--orbit", "40",
               "--stats-json", stats, "-q"] + self.threads + VIEW + \
              ([] if c["shading"] else ["--no-shading"]) + force_flag(self.octrender, "render") + \
              keep_alpha(self.octrender)
        wall, rss = timed(cmd)
        with open(stats) as f:
            j = json.load(f)
        later = j["frames"][1:]
        rec = {"case": name, "what": tag, "size": size, "lod": lod, "run": run_i, "wall_s": wall,
               "rss_mib": rss, "level": j["lod_level"], "voxel_pixels": j["voxel_pixels"],
               "frame0_ms": j["frames"][0]["wall_ms"],
               "later_ms": median(fr["wall_ms"] for fr in later) if later else None,
               "bytes0": j["frames"][0]["bytes_decompressed"],
               "bytes_later": median(fr["bytes_decompressed"] for fr in later) if later else None,
               "image": img if frames == 1 else img[:-4] + "_0000.png", "command": " ".join(cmd)}
        self.runs.append(rec)
        return rec

    def progressive(self, name, octv, size, run_i):
        c = CASES[name]
        img = os.path.join(self.work, "images", f"{name}_{size}_progressive.png")
        if os.path.exists(img):
            os.remove(img)
        stats = img[:-4] + ".json"
        cmd = [self.octrender, "render", octv, "-o", img, "--preset", c["preset"], "--progressive",
               "--size", f"{size}x{size}", "--stats-json", stats, "-q"] + self.threads + VIEW + \
              ([] if c["shading"] else ["--no-shading"]) + force_flag(self.octrender, "render") + \
              keep_alpha(self.octrender)
        t = time.monotonic()
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        first = None
        while p.poll() is None:
            if first is None and os.path.exists(img):
                first = time.monotonic() - t
            time.sleep(0.002)
        wall = time.monotonic() - t
        if p.returncode != 0:
            sys.exit(f"lod_bench: failed: {' '.join(cmd)}\n{p.stderr.read()}")
        if first is None:
            first = wall
        with open(stats) as f:
            j = json.load(f)
        rec = {"case": name, "what": "progressive", "size": size, "lod": "auto", "run": run_i,
               "wall_s": wall, "first_image_s": first, "level": j["lod_level"],
               "refinements": j.get("progressive", []), "command": " ".join(cmd)}
        self.runs.append(rec)
        return rec

    def compare(self, a, b):
        out = run([self.octrender, "compare", a, b, "--json"], capture_output=True, text=True).stdout
        return json.loads(out)["rmse"]

    def case(self, name):
        octv, dims = self.builds(name)
        for size in [] if self.args.builds_only else self.args.sizes:
            self.log(f"{name} at {size}x{size}")
            for run_i in range(self.args.runs):
                for lod in ("0", "auto"):
                    self.render(name, octv, size, lod, 1, run_i, "frame")
                    self.render(name, octv, size, lod, self.args.frames, run_i, "turntable")
                self.progressive(name, octv, size, run_i)
            self.summarise(name, octv, dims, size)

    def summarise(self, name, octv, dims, size):
        def pick(what, lod, key):
            return median(r[key] for r in self.runs if r["case"] == name and r.get("size") == size
                          and r["what"] == what and r["lod"] == lod)
        rows = []
        add = lambda figure, auto, lod0, target="", met=None: rows.append(
            {"case": name, "size": size, "figure": figure, "auto": auto, "lod0": lod0,
             "ratio": (lod0 / auto if auto else None) if isinstance(auto, (int, float)) and
             isinstance(lod0, (int, float)) else None, "target": target, "met": met})
        frame = [r for r in self.runs if r["case"] == name and r.get("size") == size and r["what"] == "frame"]
        level = next(r["level"] for r in frame if r["lod"] == "auto")
        add("level drawn (auto) / voxel pixels", level, next(r["voxel_pixels"] for r in frame if r["lod"] == "auto"))
        add("first frame, process wall s", pick("frame", "auto", "wall_s"), pick("frame", "0", "wall_s"))
        prog = pick("progressive", "auto", "first_image_s")
        add("progressive: first image s", prog, None, "<= 1.0", prog <= 1.0)
        later_auto, later0 = pick("turntable", "auto", "later_ms"), pick("turntable", "0", "later_ms")
        speedup = later0 / later_auto
        add("later frames ms (lod0 / auto = speedup)", later_auto, later0,
            ">= 4 at 512" if size == 512 else "", speedup >= 4 if size == 512 else None)
        add("bytes decompressed, frame 0", pick("turntable", "auto", "bytes0"), pick("turntable", "0", "bytes0"))
        add("bytes decompressed, later frames", pick("turntable", "auto", "bytes_later"),
            pick("turntable", "0", "bytes_later"))
        auto_img = next(r["image"] for r in frame if r["lod"] == "auto")
        lod0_img = next(r["image"] for r in frame if r["lod"] == "0")
        add("RMSE auto against lod 0", self.compare(auto_img, lod0_img), 0.0)
        if size in self.args.truth_sizes:
            for ss in self.args.truth_supersample:
                truth = self.truth(name, octv, dims, size, ss)
                add(f"RMSE against the truth (step {self.args.truth_step:g}, {ss}x{ss} per pixel)",
                    self.compare(auto_img, truth), self.compare(lod0_img, truth))
        self.summary += rows
        for r in rows:
            print(f"{name:8} {size:5} {r['figure']:44} auto {fmt(r['auto']):>12} lod0 {fmt(r['lod0']):>12} "
                  f"ratio {fmt(r['ratio']):>8} {r['target']} {'' if r['met'] is None else ('met' if r['met'] else 'MISSED')}",
                  flush=True)

    def write(self):
        header = {"machine": machine(), "build": build_type(self.args.build),
                  "commit": git_rev(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                  "date": datetime.datetime.now().isoformat(timespec="seconds"),
                  "threads": self.args.threads, "runs": self.args.runs}
        with open(os.path.join(self.args.out, "lod_bench.json"), "w") as f:
            json.dump({"header": header, "runs": self.runs, "summary": self.summary}, f, indent=1)
        for fname, rows in (("lod_bench_runs.csv", self.runs), ("lod_bench_summary.csv", self.summary)):
            keys = sorted({k for r in rows for k in r})
            with open(os.path.join(self.args.out, fname), "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=keys)
                w.writeheader()
                for r in rows:
                    w.writerow({k: (json.dumps(v) if isinstance(v, (dict, list)) else v) for k, v in r.items()})
        print(os.path.join(self.args.out, "lod_bench_summary.csv"))


def fmt(v):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", default=os.path.join(root, "build"))
    ap.add_argument("--work", default=f"/tmp/octvol-lod-bench-{getpass.getuser()}")
    ap.add_argument("--out", default=None)
    ap.add_argument("--cases", default="vessels,vessels-max,dense")
    ap.add_argument("--sizes", default=None, help="image sides, comma-separated (default 512,1024)")
    ap.add_argument("--truth-sizes", default="512")
    ap.add_argument("--truth-step", type=float, default=0.25)
    ap.add_argument("--truth-supersample", default="1,2",
                    help="truths with N x N rays per pixel, box-filtered (default 1,2)")
    ap.add_argument("--runs", type=int, default=3, help="renders per figure (median)")
    ap.add_argument("--build-runs", type=int, default=2, help="octbuild runs per file (median)")
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--builds-only", action="store_true", help="the octbuild figures only")
    ap.add_argument("--no-build", action="store_true",
                    help="render the .octv files an earlier run left in --work (no octbuild figures)")
    args = ap.parse_args()
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    args.out = args.out or os.path.join(root, "bench", "results", f"lod-{stamp}")
    args.sizes = [int(s) for s in (args.sizes or ("256,512" if args.quick else "512,1024")).split(",")]
    args.truth_sizes = [int(s) for s in args.truth_sizes.split(",") if s]
    args.truth_supersample = [int(s) for s in args.truth_supersample.split(",") if s]
    if args.quick:
        args.truth_sizes = [s for s in args.sizes if s <= 512]
        args.runs = min(args.runs, 1)
        args.build_runs = min(args.build_runs, 1)
    if args.frames < 2:
        sys.exit("lod_bench: --frames must be at least 2 (later frames are frames 1..)")
    if not os.path.exists(os.path.join(args.build, "bin", "octrender")):
        sys.exit(f"lod_bench: {args.build}/bin/octrender is missing: build first")
    b = Bench(args)
    for name in args.cases.split(","):
        if name not in CASES:
            sys.exit(f"lod_bench: unknown case {name!r}: {', '.join(CASES)}")
        b.case(name)
        b.write()


if __name__ == "__main__":
    main()

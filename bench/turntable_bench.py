#!/usr/bin/python3
"""A turntable's cost against its frames' (issue 12): how much longer a whole
octrender run of N frames written as PNGs takes than the sum of its frames' render
times.

It builds ch2 (mricron-data) once, then runs
  octrender render ch2.octv -o f.png --preset surface --size 512x512 --frames 24
      --threads 2 --stats-json s.json
for each variant, --runs times, interleaved (each variant once, then again) so
that the machine's load falls on all alike. Per variant it prints the medians over
runs of: the process's wall time, the frame loop's (frames_wall_ms, where the
build reports it), the sum of the frames' render times (wall_ms), their ratios, the
writer thread's wall and CPU time (write_ms, write_cpu_ms, where reported), the
render loop's wait on it (write_wait_ms) and the PNG bytes per frame.
Target: the whole run at most 1.2x the sum of its frames' render times.

Variants are octrender binaries with optional environment settings, named
NAME=BINARY[,VAR=VALUE...], for example
  --variant old=/tmp/aw-old/octrender --variant new=build/bin/octrender
(default: build/bin/octrender only).

Usage: bench/turntable_bench.py [--build build] [--work DIR] [--runs 5]
       [--frames 24] [--size 512] [--threads 2] [--variant NAME=BINARY[,VAR=VALUE...] ...]
Not a test: it measures and reports, asserting nothing.
"""
from benchlib import build_type, force_flag, full_resolution, git_rev, machine, run
import argparse
import glob
import json
import os
import statistics
import subprocess
import tempfile
import time

CH2 = "/usr/share/mricron/templates/ch2.nii.gz"


def parse_variant(text):
    name, sep, rest = text.partition("=")
    if not sep or not name or not rest:
        raise argparse.ArgumentTypeError(f"variant {text!r}: expected NAME=BINARY[,VAR=VALUE...]")
    binary, *settings = rest.split(",")
    env = {}
    for s in settings:
        key, sep, value = s.partition("=")
        if not sep:
            raise argparse.ArgumentTypeError(f"variant {text!r}: {s!r} is not VAR=VALUE")
        env[key] = value
    return name, binary, env


def one_run(binary, env, volume, out_dir, args):
    for f in glob.glob(os.path.join(out_dir, "*")):
        os.remove(f)
    stats = os.path.join(out_dir, "s.json")
    cmd = [binary, "render", volume, "-o", os.path.join(out_dir, "f.png"), "--preset", "surface",
           "--size", f"{args.size}x{args.size}", "--frames", str(args.frames),
           "--threads", str(args.threads), "--stats-json", stats, "--quiet"] + full_resolution(binary) + \
        force_flag(binary, "render")
    t = time.monotonic()
    subprocess.run(cmd, check=True, env={**os.environ, **env})
    wall = time.monotonic() - t
    with open(stats) as f:
        j = json.load(f)
    pngs = glob.glob(os.path.join(out_dir, "f_*.png"))
    return {
        "wall": wall,
        "loop": j.get("frames_wall_ms", float("nan")) / 1e3,
        "render": sum(fr["wall_ms"] for fr in j["frames"]) / 1e3,
        "write": j.get("write_ms", float("nan")) / 1e3,
        "write_cpu": j.get("write_cpu_ms", float("nan")) / 1e3,
        "wait": j.get("write_wait_ms", float("nan")) / 1e3,
        "bytes": sum(os.path.getsize(p) for p in pngs) / max(1, len(pngs)),
    }


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--build", default=os.path.join(here, "..", "build"))
    p.add_argument("--work", default=None)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--frames", type=int, default=24)
    p.add_argument("--size", type=int, default=512)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--variant", type=parse_variant, action="append", default=[])
    args = p.parse_args()
    variants = args.variant or [("build", os.path.join(args.build, "bin", "octrender"), {})]
    work = args.work or tempfile.mkdtemp(prefix="turntable_bench-")
    os.makedirs(work, exist_ok=True)
    print(machine())
    print(f"build {os.path.abspath(args.build)} ({build_type(args.build)}), "
          f"commit {git_rev(os.path.join(here, '..'))}; work {work}")
    volume = os.path.join(work, "ch2.octv")
    if not os.path.exists(volume):
        run([os.path.join(args.build, "bin", "octbuild"), CH2, "-o", volume, "--quiet"],
            stdout=subprocess.DEVNULL)
    results = {name: [] for name, _, _ in variants}
    for _ in range(args.runs):
        for name, binary, env in variants:
            out_dir = os.path.join(work, name)
            os.makedirs(out_dir, exist_ok=True)
            results[name].append(one_run(binary, env, volume, out_dir, args))

    print(f"\n{args.frames} frames of ch2 surface at {args.size}x{args.size}, --threads "
          f"{args.threads}, median of {args.runs} runs (seconds):")
    print(f"{'variant':<14}{'run':>7}{'loop':>7}{'render':>8}{'run/render':>11}"
          f"{'loop/render':>12}{'write':>7}{'w.cpu':>7}{'waited':>7}{'PNG bytes':>11}")
    for name, _, _ in variants:
        rs = results[name]
        med = {k: statistics.median(r[k] for r in rs) for k in rs[0]}
        run_ratio = statistics.median(r["wall"] / r["render"] for r in rs)
        loop_ratio = statistics.median(r["loop"] / r["render"] for r in rs)
        print(f"{name:<14}{med['wall']:7.3f}{med['loop']:7.3f}{med['render']:8.3f}"
              f"{run_ratio:11.2f}{loop_ratio:12.2f}{med['write']:7.3f}{med['write_cpu']:7.3f}"
              f"{med['wait']:7.3f}"
              f"{med['bytes']:11.0f}")
    print("\nrun: the process, start to exit; loop: the first render to the last file; "
          "render: the frames' wall_ms summed; write, w.cpu: the writer thread's wall and CPU "
          "time; waited: the "
          "render loop's wait on the writer. Target: run/render <= 1.2.")


if __name__ == "__main__":
    main()

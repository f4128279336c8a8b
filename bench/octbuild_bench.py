#!/usr/bin/env python3
"""octbuild benchmark: phase times, throughput, peak memory, size, blocks.

Runs octbuild several times on each input and prints the median of every figure,
one table per input. Inputs: ch2 (mricron-data), brainsmall (libvolpack1-dev), the
synthetic vessels at the paper's size (419x419x1218), and a synthetic 4 GiB vessel
volume (2048x2048x1024 uint8) for the bounded-memory target.

Usage: bench/octbuild_bench.py [--build build] [--runs 5] [--work DIR] [--skip-big]
       [--threads N] [--level 3]

Targets (issue 2): >= 150 MB/s of uint8 input; ch2's file <= 50% of raw; the 4 GiB
input converted with peak RSS < 1 GiB. Not a test: it reports, it asserts nothing.
"""
from benchlib import build_type, force_flag, git_rev, machine, run
import argparse
import json
import os
import statistics
import sys
import tempfile
import time

CH2 = "/usr/share/mricron/templates/ch2.nii.gz"
BRAINSMALL = "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den"


def build_once(octbuild, args, out, stats, threads, level):
    cmd = [octbuild] + args + ["-o", out, "--force", "-q", "--stats-json", stats,
                               "--level", str(level)]
    if threads:
        cmd += ["--threads", str(threads)]
    run(cmd)
    with open(stats) as f:
        return json.load(f)


def median(values):
    return statistics.median(values)


def report(name, results):
    secs = {k: median([r["seconds"][k] for r in results])
            for k in ("read", "octree", "select", "compress", "write", "total")}
    r0 = results[0]
    mb = r0["input_bytes"] / 1e6
    rate = median([r["input_bytes"] / 1e6 / r["seconds"]["total"] for r in results])
    rss = median([r["peak_rss_mib"] for r in results])
    print(f"\n## {name}: {r0['input_bytes'] / 2**20:.1f} MiB of voxels, {len(results)} runs, "
          f"{r0['threads']} threads")
    print(f"| phase | median s |\n| --- | --- |")
    for k in ("read", "octree", "select", "compress", "write", "total"):
        print(f"| {k} | {secs[k]:.3f} |")
    print(f"input rate: {rate:.0f} MB/s (median over runs; {mb:.1f} MB)")
    print(f"peak RSS: {rss:.0f} MiB")
    print(f"file: {r0['file_bytes'] / 2**20:.2f} MiB = {100 * r0['file_bytes'] / r0['input_bytes']:.1f}% "
          f"of raw; bricks stored {r0['stored_bricks']} of {r0['bricks']}; nodes {r0['nodes']}")
    for s in r0["selections"]:
        sizes = ", ".join(f"{k}^3: {v}" for k, v in s["blocks_by_size"].items())
        empty = (s["covered_voxels"] - s["non_empty_voxels"]) / max(1, s["covered_voxels"])
        print(f"selection {s['name']} [{s['lo']:g}, {s['hi']:g}]: {s['blocks']} blocks ({sizes}); "
              f"empty inside blocks {100 * empty:.1f}%; covered {s['covered_voxels']} voxels")
    return {"name": name, "rate_mb_s": rate, "peak_rss_mib": rss, "seconds": secs,
            "file_ratio": r0["file_bytes"] / r0["input_bytes"]}


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", default=os.path.join(root, "build"))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--work", default=None, help="scratch folder (needs ~9 GB for the big input)")
    ap.add_argument("--skip-big", action="store_true", help="skip the 4 GiB input")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--level", type=int, default=3)
    args = ap.parse_args()
    bindir = os.path.join(args.build, "bin")
    octbuild, octsample = os.path.join(bindir, "octbuild"), os.path.join(bindir, "octsample")
    work = args.work or tempfile.mkdtemp(prefix="octbuild-bench-")
    os.makedirs(work, exist_ok=True)
    print(f"# octbuild benchmark\nmachine: {machine()}\nbuild: {build_type(args.build)}, commit {git_rev(root)}, "
          f"zstd level {args.level}\nwork: {work}")

    inputs = []
    if os.path.exists(CH2):
        inputs.append(("ch2 (181x217x181 uint8)", [CH2, "--range", "brain=40:255"]))
    if os.path.exists(BRAINSMALL):
        inputs.append(("brainsmall (128x128x84 uint8)",
                       [BRAINSMALL, "--dims", "128,128,84", "--header", "62", "--range", "head=30:255"]))
    vessels = os.path.join(work, "vessels.raw")
    run([octsample, "vessels", "-o", vessels, "-q"] + force_flag(octsample))
    inputs.append(("vessels (419x419x1218 uint8)",
                   [vessels, "--dims", "419,419,1218", "--range", "vessels=20:255"]))

    summary = []
    for name, cmd in inputs:
        results = [build_once(octbuild, cmd, os.path.join(work, "out.octv"),
                              os.path.join(work, "stats.json"), args.threads, args.level)
                   for _ in range(args.runs)]
        summary.append(report(name, results))

    if not args.skip_big:
        big = os.path.join(work, "big.raw")
        t = time.time()
        run([octsample, "vessels", "--dims", "2048,2048,1024", "-o", big, "-q"] + force_flag(octsample))
        print(f"\n(generated the 4 GiB input in {time.time() - t:.1f} s)")
        # Drop it from the page cache's advantage: one run is a cold-ish read anyway.
        results = [build_once(octbuild, [big, "--dims", "2048,2048,1024", "--range", "vessels=20:255"],
                              os.path.join(work, "big.octv"), os.path.join(work, "stats.json"),
                              args.threads, args.level)
                   for _ in range(max(1, min(args.runs, 3)))]
        summary.append(report("synthetic vessels 2048x2048x1024 uint8 (4 GiB)", results))
        os.remove(big)
        os.remove(os.path.join(work, "big.octv"))

    print("\n## Targets")
    for s in summary:
        print(f"- {s['name']}: {s['rate_mb_s']:.0f} MB/s (target >= 150), file {100 * s['file_ratio']:.1f}% "
              f"of raw, peak RSS {s['peak_rss_mib']:.0f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())

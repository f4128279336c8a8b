#!/usr/bin/env python3
"""Perspective against parallel projection, method by method (issue 14).

Per case (ch2 with presets surface and translucent, and the knot with surface) at
--size (default 512, square): an orbit of --frames frames (default 8 over 360
degrees, elevation 20) rendered by each method (rc, rc-brute, reference; tm and
tm-brute with --tm) in a parallel view and with --perspective FOV (default 40),
the runs of one case alternating parallel and perspective --runs times (default 3)
so that both see the same load. Reports per method the median frame wall time of
each (tm: frames 1.. only, frame 0 uploads every texture), their ratio
(perspective / parallel), the projection phase's CPU time (rc paths) and the
samples taken, and whether rc's perspective image equals rc-brute's and how far it
is from the reference's (max channel difference out of 255).

Under perspective rc projects by ray/box intersection, as rc-brute does (templates
need parallel rays); the ratio shows what that, the per-ray directions and the
longer rays near the eye cost.

Usage: bench/perspective_bench.py [--build build] [--work DIR] [--frames 8]
       [--size 512] [--fov 40] [--runs 3] [--threads 2] [--cases ch2-surface,...] [--tm]
Not a test: it reports, it asserts nothing.
"""
from benchlib import build_type, git_rev, machine, run
from rc_bench import prepare
import argparse
import json
import os
import statistics
import sys
import tempfile

CASES = {
    "ch2-surface": ("ch2", "surface"),
    "ch2-translucent": ("ch2", "translucent"),
    "knot": ("knot", "surface"),
}


def render(octrender, octv, preset, method, a, fov, tag):
    stats = os.path.join(a.work, f"{tag}.json")
    image = os.path.join(a.work, f"{tag}.exr")
    cmd = [octrender, "render", octv, "-o", image, "--method", method, "--preset", preset,
           "--size", f"{a.size}x{a.size}", "--frames", str(a.frames), "--orbit", "360",
           "--elevation", "20", "--threads", str(a.threads), "--lod", "0", "--stats-json",
           stats, "--force", "-q"]
    if fov:
        cmd += ["--perspective", str(fov)]
    run(cmd)
    with open(stats) as f:
        frames = json.load(f)["frames"]
    first = 1 if method.startswith("tm") else 0
    return {
        "wall": [fr["wall_ms"] for fr in frames[first:]],
        "projection": [fr.get("projection_cpu_ms", 0.0) for fr in frames[first:]],
        "samples": [fr.get("samples", 0) for fr in frames[first:]],
        "image": image.replace(".exr", "_0000.exr") if a.frames > 1 else image,
    }


def difference(octrender, a, b):
    """(identical, max channel difference out of 255, PSNR dB) of two images."""
    out = json.loads(run([octrender, "compare", a, b, "--json"], capture_output=True,
                         text=True).stdout)
    return out["identical"], out["max_abs"] * 255, out["psnr_db"]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--build", default="build")
    p.add_argument("--work")
    p.add_argument("--frames", type=int, default=8)
    p.add_argument("--size", type=int, default=512)
    p.add_argument("--fov", type=float, default=40)
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--cases", default=",".join(CASES))
    p.add_argument("--tm", action="store_true", help="also tm and tm-brute")
    a = p.parse_args()
    a.work = a.work or tempfile.mkdtemp(prefix="perspective_bench.")
    os.makedirs(a.work, exist_ok=True)
    bindir = os.path.join(a.build, "bin")
    octrender = os.path.join(bindir, "octrender")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    print(machine())
    print(f"build {build_type(a.build)}, commit {git_rev(root)}, {a.threads} threads, "
          f"{a.size}x{a.size}, {a.frames} frames, --perspective {a.fov:g}, {a.runs} runs "
          f"alternating; work {a.work}")
    methods = ["rc", "rc-brute", "reference"] + (["tm", "tm-brute"] if a.tm else [])
    built = {}
    for case in a.cases.split(","):
        dataset, preset = CASES[case]
        if dataset not in built:
            built[dataset] = prepare(dataset, bindir, a.work, lambda s: print(s, flush=True))
        octv = built[dataset]
        if not octv:
            print(f"{case}: input missing, skipped")
            continue
        print(f"\n{case}")
        print(f"  {'method':<10} {'parallel ms':>12} {'persp. ms':>10} {'ratio':>6} "
              f"{'proj. par.':>10} {'proj. persp.':>12} {'samples par.':>13} {'persp.':>11}")
        last = {}
        for m in methods:
            par, per = {"wall": [], "projection": [], "samples": []}, {
                "wall": [], "projection": [], "samples": []}
            for r in range(a.runs):
                for fov, acc in ((0, par), (a.fov, per)):
                    got = render(octrender, octv, preset, m, a, fov, f"{case}_{m}_{fov:g}_{r}")
                    for k in acc:
                        acc[k] += got[k]
                    last[(m, fov)] = got["image"]
            med = {k: statistics.median(v) for k, v in par.items()}
            mep = {k: statistics.median(v) for k, v in per.items()}
            print(f"  {m:<10} {med['wall']:>12.0f} {mep['wall']:>10.0f} "
                  f"{mep['wall'] / med['wall']:>6.2f} {med['projection']:>10.0f} "
                  f"{mep['projection']:>12.0f} {med['samples']:>13.0f} {mep['samples']:>11.0f}",
                  flush=True)
        for fov in (0, a.fov):
            view = f"perspective {a.fov:g}" if fov else "parallel"
            rc, brute, ref = (last[(m, fov)] for m in ("rc", "rc-brute", "reference"))
            same = difference(octrender, rc, brute)[0]
            _, worst, psnr = difference(octrender, rc, ref)
            line = (f"  {view}, frame 0: rc {'==' if same else '!='} rc-brute (every float); "
                    f"rc against the reference: max {worst:.3f}/255, {psnr:.1f} dB")
            if a.tm:
                _, worst, psnr = difference(octrender, last[("tm", fov)], ref)
                line += f"; tm (pre-classified): max {worst:.1f}/255, {psnr:.1f} dB"
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())

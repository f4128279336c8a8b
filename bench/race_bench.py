#!/usr/bin/python3
"""The VolPack race: octrender rc against VolPack's shear-warp on the ramp cases of
bench/evaluate.py's time-against-error chart, both in the same run.

Per case (brainsmall 256, ch2 256 and 512, knot 256; preset ramp, lit, the chart's
view) it renders the chart's ground truth once, then VolPack (bench/volpack, as
evaluate.py runs it) and each octrender variant, and reports each one's median wall
time per frame (frame 0 a warm-up), its RMSE against the truth, and the ratio of its
time to VolPack's. A variant wins a case when its ratio is at most 1 and its RMSE at
most VolPack's. Runs are interleaved (VolPack, then each variant, --runs times) so
that the machine's load falls on all alike; the medians are over runs.

Variants are octrender flag sets, named NAME=FLAGS, for example
  --variant "step1=--step 1" --variant "step2=--step 2"
(default: rc at steps 0.5, 1 and 2). A name starting "before:" runs the octrender of
--before (a bin folder of an earlier build), so that a change is raced against what
it replaces in the same run.

Usage: bench/race_bench.py [--build build] [--out DIR] [--threads 2] [--runs 3]
       [--frames 6] [--cases brainsmall,ch2-256,ch2-512,knot] [--variant NAME=FLAGS ...]
       [--before BIN_DIR]
Writes race.csv and race.md into --out (default bench/results/race-YYYYmmdd-HHMMSS).
Not a test: it measures and reports, asserting nothing.
"""
from benchlib import build_type, git_rev, machine
from evaluate import Eval
import argparse
import datetime
import os
import shlex
import shutil
import statistics
import sys

CASES = {  # name -> (dataset, image size)
    "brainsmall": ("brainsmall", 256),
    "ch2-256": ("ch2", 256),
    "ch2-512": ("ch2", 512),
    "knot": ("knot", 256),
}
DEFAULT_VARIANTS = ["step0.5=--step 0.5", "step1=--step 1", "step2=--step 2"]


def parse_variant(text):
    name, sep, flags = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"variant {text!r}: expected NAME=FLAGS")
    return name, shlex.split(flags)


def race(ev, args, variants):
    rows = []
    volpack = ev.compile_volpack()
    if not volpack:
        sys.exit("race_bench: VolPack is needed (gcc and libvolpack1-dev; scripts/setup.sh --bench)")
    for case in args.cases:
        ds, size = CASES[case]
        d = ev.dataset(ds)
        truth = ev.truth(d, f"{ds}-ramp", "ramp", size, True)
        times = {"volpack": []}
        errors = {}
        rates = {"volpack": (float("nan"), float("nan"))}  # samples, M samples/s per core
        for name, _ in variants:
            times[name] = []
        for r in range(args.runs):
            p = ev.volpack_point(volpack, d, f"{ds}-ramp", size, truth, True)
            times["volpack"].append(p["ms"])
            errors["volpack"] = p["rmse"]
            for name, flags in variants:
                step = 1.0
                if "--step" in flags:
                    step = float(flags[flags.index("--step") + 1])
                    flags = flags[:flags.index("--step")] + flags[flags.index("--step") + 2:]
                tag = f"race_{case}_{name.replace(':', '_')}"
                saved = ev.octrender
                if name.startswith("before:"):
                    ev.octrender = args.before_octrender
                try:
                    j = ev.render(d, tag, "rc", "ramp", size, step, args.frames, flags, truth)
                finally:
                    ev.octrender = saved
                times[name].append(j["median"]["wall_ms"])
                errors[name] = j["median"]["compare_rmse"]
                m = j["median"]
                rates[name] = (m["samples"], m["samples"] / (m["sampling_cpu_ms"] * 1e3))
        vp = statistics.median(times["volpack"])
        for name in ["volpack"] + [n for n, _ in variants]:
            ms = statistics.median(times[name])
            rows.append({"case": case, "size": size, "method": name, "ms": round(ms, 3),
                         "rmse": errors[name], "ratio": round(ms / vp, 3),
                         "wins": name != "volpack" and ms <= vp and errors[name] <= errors["volpack"],
                         "samples": rates[name][0], "msamples_per_core_s": round(rates[name][1], 2),
                         "runs_ms": " ".join(f"{t:.2f}" for t in times[name])})
        ev.log(f"race: {case} done")
    return rows


def write(ev, header, rows):
    out = ev.out
    ev.write_csv("race.csv", rows)
    lines = ["# The VolPack race", "", f"- machine: {header['machine']}",
             f"- build: {header['build']}, commit {header['commit']}, {header['threads']} threads "
             f"(VolPack: one), median of {header['runs']} interleaved runs",
             "", "| case | method | ms/frame | RMSE | ratio to VolPack | dominates VolPack | samples | M samples/s/core |",
             "| --- | --- | ---: | ---: | ---: | --- | ---: | ---: |"]
    for r in rows:
        lines.append(f"| {r['case']} {r['size']} | {r['method']} | {r['ms']:.2f} | {r['rmse']:.5f} | "
                     f"{r['ratio']:.2f} | {'yes' if r['wins'] else ''} | {r['samples']:.0f} | "
                     f"{r['msamples_per_core_s']:.1f} |")
    with open(os.path.join(out, "race.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", default=os.path.join(root, "build"))
    ap.add_argument("--out", default=None)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--frames", type=int, default=6, help="per octrender run; frame 0 is a warm-up")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--variant", action="append", type=parse_variant, default=None)
    ap.add_argument("--before", default=None, help="bin folder of an earlier build, for before: variants")
    args = ap.parse_args()
    args.cases = [c for c in args.cases.split(",") if c]
    unknown = [c for c in args.cases if c not in CASES]
    if unknown:
        sys.exit(f"race_bench: unknown case {unknown[0]!r}; cases: {', '.join(CASES)}")
    if args.frames < 2:
        sys.exit("race_bench: --frames must be at least 2 (frame 0 is a warm-up)")
    variants = args.variant or [parse_variant(v) for v in DEFAULT_VARIANTS]
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    args.out = args.out or os.path.join(root, "bench", "results", f"race-{stamp}")
    args.quick = False
    ev = Eval(args, root)
    if any(n.startswith("before:") for n, _ in variants):
        if not args.before or not os.path.exists(os.path.join(args.before, "octrender")):
            sys.exit("race_bench: before: variants need --before BIN_DIR holding octrender")
        args.before_octrender = os.path.join(ev.bin, "octrender-before")
        shutil.copy2(os.path.join(args.before, "octrender"), args.before_octrender)
    header = {"machine": machine(), "build": build_type(args.build), "commit": git_rev(root),
              "threads": args.threads, "runs": args.runs}
    write(ev, header, race(ev, args, variants))


if __name__ == "__main__":
    main()

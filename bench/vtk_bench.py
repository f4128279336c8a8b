#!/usr/bin/python3
"""The VTK race (issue 12): octrender's tm and rc against VTK 9's GPU raycast mapper
(vtkOpenGLGPUVolumeRayCastMapper, in the same llvmpipe as tm) and its CPU one
(vtkFixedPointVolumeRayCastMapper), on ch2 at 512x512 with presets surface,
translucent and ramp, lit, from the chart's view (azimuth 30, elevation 20).

Per case it renders bench/evaluate.py's ground truth once (the reference raycaster
at step 1/8, 4x4 supersampled, no early termination), then, --runs times, each
method in turn (the order rotates from run to run, so that the machine's load falls
on all alike): VTK through bench/vtk_render.py (--frames - 1 timed frames after one
warm-up), octrender through `octrender render --frames N --orbit 0` (frame 0 a
warm-up). A method's time is the median over runs of its median frame; its error is
the RMSE in RGB over black against the truth (`octrender compare --rgb`: VTK's
images have no alpha), and the ratio is its time over VTK GPU's. Goal (issue 12): tm
at most VTK GPU's time on the same rasterizer.

Threads: octrender runs with --threads (default 2: every core here; tm passes it to
llvmpipe as LP_NUM_THREADS); VTK as it runs by default: its CPU mapper on
vtkMultiThreader's default (every core), its GPU mapper on llvmpipe's default
(LP_NUM_THREADS unset: one thread per core). Both are printed with the table.

Usage: bench/vtk_bench.py [--build build] [--out DIR] [--threads 2] [--runs 3]
       [--frames 6] [--presets surface,translucent,ramp] [--size 512] [--step 1]
       [--methods vtk-gpu,vtk-cpu,tm,rc]
Writes vtk_race.csv and vtk_race.md into --out (default
bench/results/vtk-YYYYmmdd-HHMMSS). Not a test: it measures and reports, asserting
nothing. Needs python3-vtk9 and, without a DISPLAY, xvfb (scripts/setup.sh).
"""
from benchlib import build_type, git_rev, machine
from evaluate import Eval
import argparse
import datetime
import os
import statistics
import sys

METHODS = ("vtk-gpu", "vtk-cpu", "tm", "rc")


def race(ev, args, vtk):
    rows, peers = [], {}
    d = ev.dataset("ch2")
    for preset in args.presets:
        case = f"ch2-{preset}"
        truth = ev.truth(d, case, preset, args.size, True)
        times = {m: [] for m in args.methods}
        errors, extra = {}, {}
        for r in range(args.runs):
            order = args.methods[r % len(args.methods):] + args.methods[:r % len(args.methods)]
            for m in order:
                if m.startswith("vtk-"):
                    p, j = vtk_point(ev, vtk, m[4:], d, case, preset, args, truth)
                    times[m].append(p["ms"])
                    errors[m] = p["rmse"]
                    extra[m] = p["command"]
                    peers[m] = {k: j[k] for k in ("mapper_class", "window_class", "gl_renderer",
                                                  "gl_version", "lp_num_threads", "vtk_threads", "vtk")}
                else:
                    tag = f"vtk_race_{case}_{m}"
                    j = ev.render(d, tag, m, preset, args.size, args.step, args.frames)
                    times[m].append(j["median"]["wall_ms"])
                    errors[m] = ev.compare(j["image"], truth, rgb=True)["rmse"]
                    extra[m] = j["command"]
            ev.log(f"vtk race: {case} run {r + 1}/{args.runs}: " +
                   ", ".join(f"{m} {times[m][-1]:.1f} ms" for m in args.methods))
        base = statistics.median(times["vtk-gpu"]) if "vtk-gpu" in times else float("nan")
        for m in args.methods:
            ms = statistics.median(times[m])
            rows.append({"case": case, "size": args.size, "method": m, "ms": round(ms, 3),
                         "rmse": errors[m], "ratio": round(ms / base, 3),
                         "runs_ms": " ".join(f"{t:.2f}" for t in times[m]), "command": extra[m]})
    return rows, peers


def vtk_point(ev, vtk, mapper, d, case, preset, args, truth):
    png = os.path.join(ev.images, f"vtk_race_{case}_vtk-{mapper}.png")
    j, cmd = ev.run_vtk(vtk, mapper, d, preset, args.size, args.step, args.frames - 1, png)
    c = ev.compare(png, truth, rgb=True)
    return {"ms": j["frame_ms_median"], "rmse": c["rmse"], "command": " ".join(cmd)}, j


def write(ev, header, rows, peers):
    out = ev.out
    ev.write_csv("vtk_race.csv", rows)
    g = peers.get("vtk-gpu") or peers.get("vtk-cpu") or {}
    lines = ["# The VTK race", "", f"- machine: {header['machine']}",
             f"- octrender: {header['tools']} (build {header['build']}), commit {header['commit']}; "
             f"--threads {header['threads']} (tm: LP_NUM_THREADS={header['threads']})",
             f"- VTK {g.get('vtk', '?')}: {g.get('window_class', '?')} offscreen on Xvfb, "
             f"{g.get('gl_renderer', '?')}, {g.get('gl_version', '?')}; GPU mapper: llvmpipe "
             f"LP_NUM_THREADS {peers.get('vtk-gpu', {}).get('lp_num_threads', '?')}; CPU mapper: "
             f"{peers.get('vtk-cpu', {}).get('vtk_threads', '?')} threads (vtkMultiThreader default)",
             f"- ch2 {header['size']}x{header['size']}, step {header['step']:g}, median of "
             f"{header['runs']} interleaved runs of {header['frames'] - 1} timed frames each "
             "(frame 0 excluded); RMSE in RGB over black against the ground truth",
             "", "| case | method | ms/frame | RMSE | ratio to VTK GPU |", "| --- | --- | ---: | ---: | ---: |"]
    for r in rows:
        lines.append(f"| {r['case']} {r['size']} | {r['method']} | {r['ms']:.1f} | {r['rmse']:.5f} | "
                     f"{r['ratio']:.2f} |")
    tm = [r for r in rows if r["method"] == "tm"]
    if tm and "vtk-gpu" in peers:
        met = sum(r["ratio"] <= 1 for r in tm)
        lines += ["", f"Goal (tm at most VTK GPU's time on the same rasterizer): met in {met} of "
                  f"{len(tm)} cases."]
    with open(os.path.join(out, "vtk_race.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", default=os.path.join(root, "build"))
    ap.add_argument("--out", default=None)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--frames", type=int, default=6, help="per run, frame 0 a warm-up (default 6)")
    ap.add_argument("--presets", default="surface,translucent,ramp")
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--step", type=float, default=1.0)
    ap.add_argument("--methods", default=",".join(METHODS))
    args = ap.parse_args()
    args.presets = [p for p in args.presets.split(",") if p]
    args.methods = [m for m in args.methods.split(",") if m]
    unknown = [m for m in args.methods if m not in METHODS]
    if unknown:
        sys.exit(f"vtk_bench: unknown method {unknown[0]!r}; methods: {', '.join(METHODS)}")
    if args.frames < 2:
        sys.exit("vtk_bench: --frames must be at least 2 (frame 0 is a warm-up)")
    if not os.path.exists(os.path.join(args.build, "bin", "octrender")):
        sys.exit(f"vtk_bench: {args.build}/bin/octrender is missing: build first (scripts/setup.sh)")
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    args.out = args.out or os.path.join(root, "bench", "results", f"vtk-{stamp}")
    args.quick = False
    ev = Eval(args, root)
    vtk = ev.find_vtk()
    if not vtk and any(m.startswith("vtk-") for m in args.methods):
        sys.exit("vtk_bench: VTK is needed (python3-vtk9, and xvfb without a DISPLAY; scripts/setup.sh)")
    header = {"machine": machine(), "build": build_type(args.build), "commit": git_rev(root),
              "tools": os.path.abspath(os.path.join(args.build, "bin")), "threads": args.threads,
              "runs": args.runs, "frames": args.frames, "size": args.size, "step": args.step}
    rows, peers = race(ev, args, vtk)
    header["machine"] += "; at the end " + machine().rsplit("; ", 1)[1]
    write(ev, header, rows, peers)


if __name__ == "__main__":
    main()

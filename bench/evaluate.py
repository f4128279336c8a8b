#!/usr/bin/python3
"""The evaluation suite: speed against accuracy for every method, the paper's tables
on this machine, where methods fail, and what a frame touches.

One command writes, into --out (default bench/results/eval-YYYYmmdd-HHMMSS):
  report.md        the report, with the machine, build and commit that produced it
  *.csv            every figure in the report, one row per measurement
  *.png            the charts (matplotlib)
  images/          the rendered images and ground truths

Sections:
  1. Time against error. Per case (dataset and transfer function) and image size,
     each method (rc, rc-brute, reference, tm, tm-brute, tm-post: tm with
     --texture-format value, VolPack's shear-warp for the ramp cases, and VTK's
     GPU and CPU raycast mappers, bench/vtk_render.py, for the cases read from raw
     voxels) at sampling steps 0.5, 1 and 2: median wall time per frame
     (the same view repeated, frame 0 a warm-up) against the error from the ground
     truth, with the Pareto frontier. Ground truth: the reference raycaster at step
     1/8 with 4x4 supersampled pixels and no early termination; for Marschner-Lobb,
     the analytic function rendered the same way (octsample truth), so the error
     includes reconstruction from the voxels.
  2. The paper's Tables 1, 2 and 3 on this machine, beside the paper's figures.
  3. Where methods fail: the FailureCases tests (ctest runs them too), with what
     each measured.
  4. What a frame touches: bytes decompressed, blocks and memory against the raw
     volume for narrower ranges, smaller subvolumes and smaller images; and a sparse
     volume in a box 2x wider against the same vessels in their own box.

Usage: bench/evaluate.py [--build build] [--out DIR] [--threads 2] [--quick]
--quick: one image size (256) and fewer cases, for a look in a few minutes.
Not a test: it measures and reports, asserting nothing.
"""
from benchlib import build_type, force_flag, full_resolution, git_rev, keep_alpha, machine, run
import argparse
import csv
import datetime
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import time

CH2 = "/usr/share/mricron/templates/ch2.nii.gz"
BRAINSMALL = "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den"
VTK_PYTHON = "/usr/bin/python3"  # Debian's, with python3-vtk9 (not a pyenv's python3)
METHODS = ("rc", "rc-brute", "reference", "tm", "tm-brute", "tm-post", "rc-sparse", "rc-blend",
           "rc-lod", "rc-lod1")
# Methods that are octrender flags rather than a --method name: tm classifying per
# fragment; rc with rays one projected voxel apart, refined where neighbours differ by
# more than 32/255 (the default --refine), or not refined at all; rc drawing the level
# of the file's resolution pyramid that --lod auto picks, or always level 1. Every other
# series draws full resolution (--lod 0), as the ground truth does.
METHOD_FLAGS = {"tm-post": ["--method", "tm", "--texture-format", "value"],
                "rc-sparse": ["--method", "rc", "--ray-spacing", "auto"],
                "rc-blend": ["--method", "rc", "--ray-spacing", "auto", "--refine", "255"],
                "rc-lod": ["--method", "rc", "--lod", "auto"],
                "rc-lod1": ["--method", "rc", "--lod", "1"]}


def method_flags(method, octrender):
    """The flags of one series; full resolution (--lod 0) where `octrender` has levels
    of detail (an older build, raced as a `before:` variant, has none)."""
    flags = METHOD_FLAGS.get(method, ["--method", method])
    return flags if "--lod" in flags else flags + full_resolution(octrender)
STEPS = (0.5, 1.0, 2.0)
VIEW = ["--azimuth", "30", "--elevation", "20"]
TRUTH_STEP, TRUTH_SUPERSAMPLE = 0.125, 4
# The presets' alpha support starts at this fraction of the value range
# (lib/shade/transfer_function.cpp); files store a selection for each.
SUPPORT_FROM = {"surface": 0.30, "translucent": 0.15, "ramp": 0.0, "bone": 0.5}

class Eval:
    def __init__(self, args, root):
        self.args, self.root = args, root
        self.out = args.out
        self.images = os.path.join(self.out, "images")
        self.work = os.path.join(self.out, "work")
        for d in (self.out, self.images, self.work):
            os.makedirs(d, exist_ok=True)
        # Copies of the tools, so that a rebuild during the run cannot mix builds.
        self.bin = os.path.join(self.work, "bin")
        os.makedirs(self.bin, exist_ok=True)
        for tool in ("octbuild", "octrender", "octsample"):
            shutil.copy2(os.path.join(args.build, "bin", tool), os.path.join(self.bin, tool))
        self.octbuild = os.path.join(self.bin, "octbuild")
        self.octrender = os.path.join(self.bin, "octrender")
        self.octsample = os.path.join(self.bin, "octsample")
        self.started = time.time()
        self.datasets = {}  # name -> dict(octv, raw, dims, header, build_json, info)

    def log(self, msg):
        print(f"[{time.time() - self.started:6.0f} s] {msg}", file=sys.stderr, flush=True)

    # ---- datasets ------------------------------------------------------------------

    def info(self, octv):
        return json.loads(run([self.octrender, "info", octv, "--json"], capture_output=True,
                              text=True).stdout)

    def build(self, name, source, src_args, ranges):
        """octbuild SOURCE into work/NAME.octv with a selection per range; keeps the
        build's --stats-json (Table 3's preprocessing times)."""
        octv = os.path.join(self.work, f"{name}.octv")
        stats = os.path.join(self.work, f"build_{name}.json")
        cmd = [self.octbuild, source, "-o", octv, "--force", "-q", "--stats-json", stats] + src_args
        for r in ranges:
            cmd += ["--range", r]
        run(cmd)
        with open(stats) as f:
            build_json = json.load(f)
        return octv, build_json

    def dataset(self, name):
        if name in self.datasets:
            return self.datasets[name]
        t = time.time()
        if name == "ch2":
            raw = os.path.join(self.work, "ch2.raw")
            src, src_args = CH2, []
        elif name == "brainsmall":
            src, src_args = BRAINSMALL, ["--dims", "128,128,84", "--header", "62"]
        else:
            kind = {"knot": "knot", "vessels": "vessels", "ml": "marschner-lobb"}[name]
            src = os.path.join(self.work, f"{name}.raw")
            dims_arg = ["--dims", "64,64,64"] if name == "ml" else []
            text = run([self.octsample, kind, "-o", src] + dims_arg + force_flag(self.octsample),
                       capture_output=True, text=True).stdout
            dims = text.split()[1]
            src_args = ["--dims", dims.replace("x", ",")]
        # First a plain build for the value range, then one with a selection per preset.
        octv, _ = self.build(name, src, src_args, [])
        inf = self.info(octv)
        lo, hi = inf["value_range"]
        ranges = []
        for preset, frac in SUPPORT_FROM.items():
            start = math.floor(lo + frac * (hi - lo)) if frac > 0 else lo
            ranges.append(f"{preset}={start:g}:{hi:g}")
        octv, build_json = self.build(name, src, src_args, ranges)
        inf = self.info(octv)
        d = {"name": name, "octv": octv, "source": src, "src_args": src_args, "info": inf,
             "build": build_json, "raw_bytes": inf["raw_bytes"], "ranges": ranges}
        # VolPack reads raw uint8: the exported voxels.
        if name in ("ch2", "brainsmall"):
            if name == "ch2":
                run([self.octbuild, "export", octv, "-o", raw, "--force", "-q"])
                d["raw"], d["header"] = raw, 0
            else:
                d["raw"], d["header"] = BRAINSMALL, 62
        elif name == "knot":
            d["raw"], d["header"] = src, 0
        self.datasets[name] = d
        self.log(f"dataset {name}: {'x'.join(map(str, inf['dims']))} {inf['voxel_type']}, "
                 f"built in {time.time() - t:.1f} s")
        return d

    # ---- rendering -----------------------------------------------------------------

    def render(self, d, tag, method, preset, size, step, frames, extra=(), compare=None):
        out = os.path.join(self.images, f"{tag}.png")
        stats = os.path.join(self.work, f"stats_{tag}.json")
        cmd = [self.octrender, "render", d["octv"], "-o", out] + method_flags(method, self.octrender) + \
            ["--preset", preset, "--size", f"{size}x{size}", "--step", f"{step:g}",
             "--frames", str(frames), "--orbit", "0", "--threads", str(self.args.threads),
             "--stats-json", stats, "-q"] + VIEW + list(extra) + force_flag(self.octrender, "render") + \
            keep_alpha(self.octrender)
        if compare:
            cmd += ["--compare", compare]
        run(cmd)
        with open(stats) as f:
            j = json.load(f)
        j["command"] = " ".join(cmd)
        j["image"] = out if frames == 1 else out[:-4] + "_0000.png"
        timed = j["frames"][1:] or j["frames"]
        j["median"] = {k: statistics.median(fr[k] for fr in timed)
                       for k in timed[0] if isinstance(timed[0][k], (int, float))}
        return j

    def truth(self, d, case, preset, size, shading):
        """The ground truth of one view, as a float EXR."""
        path = os.path.join(self.images, f"truth_{case}_{size}.exr")
        if os.path.exists(path):
            return path
        t = time.time()
        shade = [] if shading else ["--no-shading"]
        if d["name"] == "ml":
            cmd = [self.octsample, "truth", "marschner-lobb", "-o", path, "--dims", "64,64,64",
                   "--size", f"{size}x{size}", "--step", f"{TRUTH_STEP:g}", "--supersample",
                   str(TRUTH_SUPERSAMPLE), "--preset", preset] + VIEW + shade + \
                force_flag(self.octsample, "truth")
        else:
            # Lit by the formula itself, not rc's default table over normals.
            cmd = [self.octrender, "render", d["octv"], "-o", path, "--method", "reference"] + \
                  full_resolution(self.octrender) + \
                  ["--preset", preset, "--size", f"{size}x{size}", "--step", f"{TRUTH_STEP:g}",
                   "--supersample", str(TRUTH_SUPERSAMPLE), "--no-early-termination",
                   "--threads", str(self.args.threads), "-q"] + VIEW + \
                  (["--exact-shading"] if shading else shade) + force_flag(self.octrender, "render") + \
                  keep_alpha(self.octrender)
        run(cmd)
        self.log(f"truth {case} {size}: {time.time() - t:.1f} s")
        return path

    def compare(self, a, b, rgb=False):
        cmd = [self.octrender, "compare", a, b, "--json"] + (["--rgb"] if rgb else [])
        return json.loads(run(cmd, capture_output=True, text=True).stdout)

    # ---- 1. time against error ---------------------------------------------------

    def chart1(self):
        a = self.args
        cases = [("ch2-surface", "ch2", "surface", True), ("ch2-ramp", "ch2", "ramp", True),
                 ("brainsmall-ramp", "brainsmall", "ramp", True), ("knot-surface", "knot", "surface", True),
                 ("knot-ramp", "knot", "ramp", True),
                 ("vessels-surface", "vessels", "surface", True), ("ml-ramp", "ml", "ramp", False)]
        sizes = {"ch2-surface": [256, 512], "knot-surface": [256, 512], "ch2-ramp": [256, 512]}
        if a.quick:
            cases = [c for c in cases if c[0] in ("ch2-surface", "brainsmall-ramp", "ml-ramp")]
            sizes = {}
        volpack = self.compile_volpack()
        vtk = self.find_vtk()
        rows = []
        for case, ds, preset, shading in cases:
            d = self.dataset(ds)
            for size in (sizes.get(case, [256]) if not a.quick else [256]):
                truth = self.truth(d, case, preset, size, shading)
                shade = [] if shading else ["--no-shading"]
                for method in METHODS:
                    for step in STEPS:
                        tag = f"c1_{case}_{size}_{method}_s{step:g}"
                        j = self.render(d, tag, method, preset, size, step, a.frames, shade, truth)
                        m = j["median"]
                        rows.append({"case": case, "size": size, "method": method, "step": step,
                                     "ms": m["wall_ms"], "rmse": m["compare_rmse"],
                                     "psnr_db": m["compare_psnr_db"], "ssim": m["compare_ssim"],
                                     "max_abs": m["compare_max_abs"], "command": j["command"]})
                if volpack and "ramp" in case and "raw" in d:
                    rows.append(self.volpack_point(volpack, d, case, size, truth, shading))
                if vtk and "raw" in d:
                    for mapper in ("gpu", "cpu"):
                        for step in STEPS:
                            rows.append(self.vtk_point(vtk, mapper, d, case, preset, size, step,
                                                       truth, shading))
                self.log(f"chart 1: {case} {size} done")
        self.write_csv("time_vs_error.csv", rows)
        self.c1 = rows

    def compile_volpack(self):
        gcc = shutil.which("gcc")
        src = os.path.join(self.root, "bench", "volpack", "vp_render.c")
        if not gcc or not os.path.exists("/usr/include/volpack.h"):
            self.log("VolPack skipped: needs gcc and libvolpack1-dev")
            return None
        exe = os.path.join(self.work, "vp_render")
        run([gcc, "-O2", "-o", exe, src, "-lvolpack", "-lm"])
        return exe

    def volpack_point(self, exe, d, case, size, truth, shading):
        lo, hi = d["info"]["value_range"]
        dims = d["info"]["dims"]
        pgm = os.path.join(self.images, f"c1_{case}_{size}_volpack.pgm")
        cmd = [exe, "--input", d["raw"], "--dims", ",".join(map(str, dims)), "--header",
               str(d["header"]), "--lo", f"{lo:g}", "--hi", f"{hi:g}", "--size", f"{size}x{size}",
               "--runs", str(max(3, self.args.frames)), "--warmup", "1", "-o", pgm] + VIEW + \
              ([] if shading else ["--no-shading"])
        j = json.loads(run(cmd, capture_output=True, text=True).stdout)
        # VolPack writes grey over black; the truth's premultiplied colour is the same
        # quantity (the ramp's colour is grey), so compare RGB only.
        c = self.compare(pgm, truth, rgb=True)
        return {"case": case, "size": size, "method": "volpack", "step": float("nan"),
                "ms": j["frame_ms_median"], "rmse": c["rmse"], "psnr_db": c["psnr_db"],
                "ssim": c["ssim"], "max_abs": c["max_abs"], "command": " ".join(cmd)}

    def find_vtk(self):
        script = os.path.join(self.root, "bench", "vtk_render.py")
        probe = subprocess.run([VTK_PYTHON, "-c", "import vtkmodules.vtkRenderingVolumeOpenGL2"],
                               capture_output=True) if os.path.exists(VTK_PYTHON) else None
        if not probe or probe.returncode != 0:
            self.log("VTK skipped: needs python3-vtk9 (scripts/setup.sh installs it)")
            return None
        if not os.environ.get("DISPLAY") and not shutil.which("Xvfb"):
            self.log("VTK skipped: needs a DISPLAY or Xvfb (xvfb) for its offscreen GLX context")
            return None
        return [VTK_PYTHON, script]

    def run_vtk(self, vtk, mapper, d, preset, size, step, runs, png, shading=True):
        """bench/vtk_render.py on dataset d into png: (its JSON, the command)."""
        inf = d["info"]
        lo, hi = inf["value_range"]
        cmd = vtk + ["--input", d["raw"], "--dims", ",".join(map(str, inf["dims"])), "--type",
                     inf["voxel_type"], "--header", str(d["header"]), "--spacing",
                     ",".join(f"{s:g}" for s in inf["spacing"]), "--lo", f"{lo:g}", "--hi", f"{hi:g}",
                     "--preset", preset, "--size", f"{size}x{size}", "--step", f"{step:g}",
                     "--mapper", mapper, "--runs", str(runs), "--warmup", "1",
                     "-o", png] + VIEW + ([] if shading else ["--no-shading"])
        return json.loads(run(cmd, capture_output=True, text=True).stdout), cmd

    def vtk_point(self, vtk, mapper, d, case, preset, size, step, truth, shading):
        png = os.path.join(self.images, f"c1_{case}_{size}_vtk-{mapper}_s{step:g}.png")
        j, cmd = self.run_vtk(vtk, mapper, d, preset, size, step, max(3, self.args.frames - 1),
                              png, shading)
        # RGB over black, as VolPack's.
        c = self.compare(png, truth, rgb=True)
        return {"case": case, "size": size, "method": f"vtk-{mapper}", "step": step,
                "ms": j["frame_ms_median"], "rmse": c["rmse"], "psnr_db": c["psnr_db"],
                "ssim": c["ssim"], "max_abs": c["max_abs"], "command": " ".join(cmd)}

    # ---- 2. the paper's tables ---------------------------------------------------

    def tables(self):
        a = self.args
        t1, t2, t3 = [], [], []
        rc_cases = [("ch2", "surface"), ("ch2", "translucent"), ("knot", "surface"), ("vessels", "surface")]
        tm_cases = [("ch2", "surface"), ("ch2", "translucent"), ("knot", "surface")]
        if a.quick:
            rc_cases, tm_cases = rc_cases[:1], tm_cases[:1]
        for ds, preset in rc_cases:
            d = self.dataset(ds)
            r = {m: self.render(d, f"t1_{ds}_{preset}_{m}", m, preset, 300, 1.0, a.frames)
                 for m in ("rc", "rc-brute")}
            t1.append({"dataset": ds, "mode": preset, "blocks": r["rc"]["blocks"],
                       "template_ms": r["rc"]["median"]["template_ms"],
                       "projection_ms": r["rc"]["median"]["projection_cpu_ms"],
                       "projection_brute_ms": r["rc-brute"]["median"]["projection_cpu_ms"],
                       "sampling_ms": r["rc"]["median"]["sampling_cpu_ms"],
                       "total_ms": r["rc"]["median"]["wall_ms"],
                       "total_brute_ms": r["rc-brute"]["median"]["wall_ms"],
                       "threads": a.threads})
        for ds, preset in tm_cases:
            d = self.dataset(ds)
            r = {m: self.render(d, f"t2_{ds}_{preset}_{m}", m, preset, 512, 1.0, a.frames)
                 for m in ("tm", "tm-brute")}
            b = self.render(d, f"t2_{ds}_{preset}_tm_4mb", "tm", preset, 512, 1.0, a.frames,
                            ["--texture-memory", "4"])
            t2.append({"dataset": ds, "mode": preset, "blocks": r["tm"]["blocks"],
                       "template_ms": r["tm"]["median"]["template_ms"],
                       "pasting_ms": r["tm"]["median"]["pasting_ms"],
                       "pasting_brute_ms": r["tm-brute"]["median"]["pasting_ms"],
                       "bind_blend_ms": r["tm"]["median"]["bind_blend_ms"],
                       "total_ms": r["tm"]["median"]["wall_ms"],
                       "total_brute_ms": r["tm-brute"]["median"]["wall_ms"],
                       "budget_4mb_ms": b["median"]["wall_ms"], "budget_4mb_uploads": b["median"]["uploads"],
                       "budget_4mb_evictions": b["median"]["evictions"],
                       "budget_4mb_upload_ms": b["median"]["upload_ms"],
                       "budget_4mb_bind_blend_ms": b["median"]["bind_blend_ms"],
                       "classify_ms": r["tm"]["frames"][0]["classify_ms"],
                       "texture_mb": r["tm"]["texture_bytes"] / 1e6})
            if ds == "ch2" or ds == "knot":
                self.tm_memory = getattr(self, "tm_memory", {})
                self.tm_memory.setdefault(ds, r["tm"])
        for ds in (["ch2", "brainsmall", "knot", "vessels"] if not a.quick else ["ch2"]):
            d = self.dataset(ds)
            r = self.render(d, f"t3_{ds}_rc", "rc", "surface", 300, 1.0, 2)
            sec = d["build"]["seconds"]
            tm = getattr(self, "tm_memory", {}).get(ds)
            t3.append({"dataset": ds, "dims": "x".join(map(str, d["info"]["dims"])),
                       "raw_mb": d["raw_bytes"] / 1e6, "file_mb": d["info"]["file_bytes"] / 1e6,
                       "octree_mb": r["octree_bytes"] / 1e6, "blocks_mb": r["bytes_held"] / 1e6,
                       "image_mb": r["image_bytes"] / 1e6, "templates_mb": r["template_bytes"] / 1e6,
                       "blocks": r["blocks"], "peak_rss_mb": r["peak_rss_mib"] * 1.048576,
                       "octree_s": sec["octree"], "selection_s": sec["select"],
                       "total_build_s": sec["total"],
                       "texture_s": tm["frames"][0]["classify_ms"] / 1e3 if tm else float("nan"),
                       "texture_mb": tm["texture_bytes"] / 1e6 if tm else float("nan")})
        self.write_csv("table1_rc.csv", t1)
        self.write_csv("table2_tm.csv", t2)
        self.write_csv("table3_memory.csv", t3)
        self.t1, self.t2, self.t3 = t1, t2, t3
        self.log("tables done")

    # ---- 3. where methods fail -----------------------------------------------------

    def failures(self):
        exe = os.path.join(self.args.build, "tests", "octvol_tests")
        out = os.path.join(self.work, "failure_cases.json")
        rows = []
        if not os.path.exists(exe):
            self.log("failure cases skipped: build the tests first")
            self.fail_rows = rows
            return
        subprocess.run([exe, "--gtest_filter=FailureCases*", f"--gtest_output=json:{out}"],
                       capture_output=True, text=True)
        with open(out) as f:
            j = json.load(f)
        standard = {"name", "status", "result", "timestamp", "time", "classname", "file", "line",
                    "failures"}
        for suite in j.get("testsuites", []):
            for t in suite.get("testsuite", []):
                props = {k: v for k, v in t.items() if k not in standard}
                rows.append({"test": f"{suite['name']}.{t['name']}",
                             "passed": "failures" not in t,
                             "verdict": props.pop("verdict", ""),
                             "measured": "; ".join(f"{k} {v}" for k, v in sorted(props.items())),
                             "time": t.get("time", "")})
        self.write_csv("failure_cases.csv", rows)
        self.fail_rows = rows
        self.log("failure cases done")

    # ---- 4. what a frame touches -------------------------------------------------

    def economy(self):
        a = self.args
        d = self.dataset("ch2")
        raw = d["raw_bytes"]
        lo, hi = d["info"]["value_range"]
        rows = []

        def record(kind, x, j, brick=32, lod="0"):
            rows.append({"study": kind, "x": x, "brick": brick, "lod": lod,
                         "bytes_decompressed": j["bytes_decompressed"],
                         "blocks": sum(fr.get("bricks_loaded", 0) for fr in j["frames"]),
                         "bytes_held": j["bytes_held"],
                         "ms": j["median"]["wall_ms"], "samples": j["median"].get("samples", 0),
                         "peak_rss_mib": j["peak_rss_mib"], "raw_bytes": raw})

        # Narrower ranges: ramps whose support starts higher, each with its own selection.
        starts = [38, 76, 128, 180, 220]
        octv, _ = self.build("ch2_ranges", d["source"], d["src_args"], [f"r{s}={s}:{hi:g}" for s in starts])
        ranged = dict(d, octv=octv)
        for s in starts:
            tf = os.path.join(self.work, f"ramp_{s}.tf")
            with open(tf, "w") as f:
                f.write(f"octvol-tf 1\ninterpolation linear\n{s} 1 1 1 0\n{hi:g} 1 1 1 0.6\n")
            j = self.render_tf(ranged, f"e_range_{s}", tf)
            record("range", (hi - s) / (hi - lo), j)
        # Bricks are decompressed whole, and a block's apron reaches 2 voxels into its
        # neighbours' bricks: the subvolume and window studies run on the default 32^3
        # bricks and again on 16^3 bricks, to show that granularity.
        surface = [r for r in d["ranges"] if r.startswith("surface=")]
        octv16, _ = self.build("ch2_brick16", d["source"], d["src_args"] + ["--brick", "16"], surface)
        files = ((32, d), (16, dict(d, octv=octv16)))
        # Smaller subvolumes: the x extent cut to a fraction, centred.
        dims = d["info"]["dims"]
        for brick, ds in files:
            for frac in (1.0, 0.5, 0.25, 0.125):
                w = max(1, round(dims[0] * frac))
                x0 = (dims[0] - w) // 2
                sub = f"{x0},0,0:{x0 + w},{dims[1]},{dims[2]}"
                j = self.render(ds, f"e_sub_b{brick}_{frac:g}", "rc", "surface", 256, 1.0, a.frames,
                                ["--subvolume", sub])
                record("subvolume", frac, j, brick)
        # Smaller images of the same view (fewer samples), and smaller windows at the
        # same pixel size (a smaller part of the scene: fewer blocks extracted).
        for size in (64, 128, 256, 512) + (() if a.quick else (1024,)):
            j = self.render(d, f"e_size_{size}", "rc", "surface", size, 1.0, a.frames)
            record("image", size, j)
            # The same with --lod auto: smaller images draw coarser levels.
            j = self.render(d, f"e_size_lod_{size}", "rc-lod", "surface", size, 1.0, a.frames)
            record("image", size, j, lod="auto")
        for brick, ds in files:
            for size in (64, 128, 256, 512):
                j = self.render(ds, f"e_window_b{brick}_{size}", "rc", "surface", size, 1.0, a.frames,
                                ["--zoom", f"{512 / size:g}"])
                record("window", size, j, brick)
        self.write_csv("economy.csv", rows)
        self.econ = rows
        if not a.quick:
            self.sparse()
        self.log("economy done")

    def render_tf(self, d, tag, tf):
        out = os.path.join(self.images, f"{tag}.png")
        stats = os.path.join(self.work, f"stats_{tag}.json")
        cmd = [self.octrender, "render", d["octv"], "-o", out, "--method", "rc", "--lod", "0", "--tf", tf,
               "--size", "256x256", "--frames", str(self.args.frames), "--orbit", "0", "--threads",
               str(self.args.threads), "--stats-json", stats, "-q"] + VIEW + \
            force_flag(self.octrender, "render") + keep_alpha(self.octrender)
        run(cmd)
        with open(stats) as f:
            j = json.load(f)
        timed = j["frames"][1:]
        j["median"] = {k: statistics.median(fr[k] for fr in timed)
                       for k in timed[0] if isinstance(timed[0][k], (int, float))}
        return j

    def sparse(self):
        """The vessels in their own box against the same vessels in a box 2x wider in
        x and y (4x the voxels): at the same pixel size, rc's time should follow the
        occupied voxels, the reference's the box."""
        a = self.args
        d = self.dataset("vessels")
        nx, ny, nz = d["info"]["dims"]
        padded = os.path.join(self.work, "vessels_padded.raw")
        px, py = 2 * nx, 2 * ny
        with open(d["source"], "rb") as src, open(padded, "wb") as dst:
            zero_rows = bytes(px * (py - ny))
            left = bytes(nx // 2)
            right = bytes(px - nx - nx // 2)
            for z in range(nz):
                dst.write(bytes(px * (ny // 2)))
                for y in range(ny):
                    dst.write(left + src.read(nx) + right)
                dst.write(zero_rows[: px * (py - ny - ny // 2)])
        hi = d["info"]["value_range"][1]
        start = math.floor(SUPPORT_FROM["surface"] * hi)
        octv, _ = self.build("vessels_padded", padded, ["--dims", f"{px},{py},{nz}"],
                             [f"surface={start}:{hi:g}"])
        os.remove(padded)
        big = dict(d, octv=octv, info=self.info(octv))
        # Equal pixel size: pixel = diameter / size / zoom.
        diam = lambda x, y, z: math.sqrt(x * x + y * y + z * z)
        zoom = diam(nx, ny, nz) / diam(px, py, nz)
        res = []
        for label, ds, extra in (("own box", d, ["--zoom", f"{zoom:.6f}"]), ("2x wider box", big, [])):
            j = self.render(ds, f"e_sparse_{label.replace(' ', '_')}", "rc", "surface", 512, 1.0, a.frames, extra)
            res.append({"box": label, "dims": "x".join(map(str, ds["info"]["dims"])),
                        "voxels": math.prod(ds["info"]["dims"]), "ms": j["median"]["wall_ms"],
                        "samples": j["median"]["samples"], "blocks": j["blocks"],
                        "bytes_decompressed": j["bytes_decompressed"], "bytes_held": j["bytes_held"],
                        "peak_rss_mib": j["peak_rss_mib"]})
        self.write_csv("sparse.csv", res)
        self.sparse_rows = res

    # ---- output --------------------------------------------------------------------

    def write_csv(self, name, rows):
        if not rows:
            return
        with open(os.path.join(self.out, name), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
            w.writeheader()
            w.writerows(rows)


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", default=os.path.join(root, "build"))
    ap.add_argument("--out", default=None)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--frames", type=int, default=4, help="per run; frame 0 is a warm-up (default 4: a median of 3)")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    if args.frames < 2:
        sys.exit("evaluate: --frames must be at least 2 (frame 0 is a warm-up)")
    if not os.path.exists(os.path.join(args.build, "bin", "octrender")):
        sys.exit(f"evaluate: {args.build}/bin/octrender is missing: build first (scripts/setup.sh)")
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    args.out = args.out or os.path.join(root, "bench", "results", f"eval-{stamp}")
    ev = Eval(args, root)
    ev.header = {"machine": machine(), "build": build_type(args.build), "commit": git_rev(root),
                 "date": datetime.datetime.now().isoformat(timespec="seconds"),
                 "threads": args.threads}
    ev.chart1()
    ev.tables()
    ev.failures()
    ev.economy()
    ev.header["seconds"] = time.time() - ev.started
    import eval_report  # matplotlib is loaded only for the report
    eval_report.write(ev)
    print(os.path.join(args.out, "report.md"))


if __name__ == "__main__":
    main()

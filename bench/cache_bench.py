#!/usr/bin/python3
"""Brick-cache benchmark (issue 11): the old octrender path (every block extracted into
float value + gradient arrays, 16-31 bytes a voxel) against the new one (a brick cache
in the file's voxel type under a byte budget, `octrender render --memory MB`).

Two sets of tools are compared, --old BIN_DIR and --new BIN_DIR (folders holding
octbuild, octrender and octsample). Every measurement is run for both, interleaved
run by run (old, new, old, new, ...: noise hits both), and timings are the median of
--runs N. Each side builds its own .octv files with its own octbuild.

Cases (--cases, comma-separated; sizes are those of a full run):
  ml512      Marschner-Lobb 512^3 uint8, --preset ramp, 512x512, one frame: peak RSS
             (target: raw size + 256 MiB) and the first frame's wall time against the
             time octbuild takes to build that file (target: at most 3x).
  vessels4g  synthetic vessels 2048x2048x1024 uint8 (--seed 7), built with
             --range surface=76:255, --preset surface --size 1024x1024: first frame
             wall (target 5 s), peak RSS (target 1.5 GiB), and later frames (a
             turntable of 4 frames over 40 degrees: median of frames 1..3 wall_ms),
             no slower than the old path.
  dense4g    Marschner-Lobb 1600^3 (3.8 GiB), one ramp frame at 512x512 with
             --memory 1024: peak RSS under 1.5 GiB, and the image bit-identical
             (octrender compare --json: max_abs 0) to the same frame with a budget
             that holds everything.
  ch2        ch2 (mricron-data) surface and translucent at 512x512: median frame
             time over an orbit, old against new (bench/rc_bench.py's prepare() and
             render_run()).
  chart      first-frame wall time and peak RSS against volume size, 64^3 .. 1600^3:
             dense = Marschner-Lobb (ramp), sparse = vessels in a 2:2:1 box of about
             the same voxel count (surface), both at 512x512; a PNG.

Figures per octrender run: the whole process's wall time (what a user waits for),
frames[0].wall_ms of --stats-json, peak RSS both from the child's rusage (wait4,
ru_maxrss) and from --stats-json's peak_rss_mib. octbuild is timed the same way.
--memory is passed only to a binary whose `octrender render --help` lists it.

A binary without --memory holds ~17 bytes per voxel of its blocks plus a one-voxel
halo. Before such a run the script estimates that from `octrender info --json` and
skips the run if it exceeds --max-rss-gib (default 80% of the memory available at
start), so the old path at 1024^3 and above is reported as skipped rather than
swapping a shared machine to death; every child also runs under an address-space
limit (--as-limit-gib).

Generated inputs (raw volumes, and each side's .octv, keyed by its octbuild's hash)
are cached in --work (default /tmp/octvol-cache-bench-USER) and reused across
invocations. Results go to --out (default bench/results/cache-YYYYmmdd-HHMMSS):
cache_bench.json (everything, every run), cache_bench_runs.csv (one row per run),
cache_bench_summary.csv (the table), cache_bench_chart.png (matplotlib).

Examples:
  bench/cache_bench.py --old /tmp/octvol-old/build/bin --new build/bin --quick
  bench/cache_bench.py --old /tmp/octvol-old/build/bin --new build/bin --cases ml512,ch2
  bench/cache_bench.py --old /tmp/octvol-old/build/bin --new build/bin       # everything
  bench/cache_bench.py --old OLD --new NEW --cases dense4g --dense-size 256 --dense-memory 4

--quick: ml at 256^3, vessels 512x512x256 at 512x512, no dense4g (unless named in
--cases: then at 160^3 with --memory 1), ch2 orbit of 4 frames, chart 64^3..256^3,
--runs 1. Targets are printed beside the figures, not asserted: this is not a test.
"""
from benchlib import build_type, force_flag, full_resolution, git_rev, keep_alpha, machine
import argparse
import csv
import datetime
import getpass
import hashlib
import json
import math
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import rc_bench  # ch2: its prepare() and render_run(), not a copy of them

CH2 = rc_bench.CH2
TOOLS = ("octbuild", "octrender", "octsample")
ALL_CASES = ("ml512", "vessels4g", "dense4g", "ch2", "chart")
QUICK_CASES = ("ml512", "vessels4g", "ch2", "chart")
MIB = 2**20
# The presets' alpha support starts at this fraction of the value range
# (lib/shade/transfer_function.cpp).
SUPPORT_FROM = {"surface": 0.30, "translucent": 0.15, "ramp": 0.0, "bone": 0.55}
# What the old path holds per voxel of an extracted block with its halo: value and
# gradient floats (bytes_held / sum (s+2)^3 over blocks = 17 on ML and the vessels).
OLD_BYTES_PER_HALO_VOXEL = 17
VESSELS_RANGE = "surface=76:255"


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def meminfo(key):
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


# --- one child process, timed, with its own rusage -----------------------------------

class Runner:
    def __init__(self, as_limit_bytes):
        self.as_limit = as_limit_bytes

    def _limit(self):
        if self.as_limit:
            resource.setrlimit(resource.RLIMIT_AS, (self.as_limit, self.as_limit))

    def __call__(self, cmd, stdout_path=None):
        """Runs CMD; returns wall seconds, peak RSS (MiB, the child's ru_maxrss), CPU
        seconds, exit code, and the tail of stderr (and stdout unless redirected)."""
        with tempfile.TemporaryFile() as err, \
                (open(stdout_path, "wb") if stdout_path else tempfile.TemporaryFile()) as out:
            t = time.perf_counter()
            p = subprocess.Popen(cmd, stdout=out, stderr=err, preexec_fn=self._limit)
            _, status, ru = os.wait4(p.pid, 0)
            wall = time.perf_counter() - t
            p.returncode = os.waitstatus_to_exitcode(status)
            err.seek(0)
            text = err.read().decode(errors="replace")
            if not stdout_path:
                out.seek(0)
                text = out.read().decode(errors="replace") + text
        return {"wall_s": wall, "rss_os_mib": ru.ru_maxrss / 1024.0,
                "cpu_s": ru.ru_utime + ru.ru_stime, "rc": p.returncode,
                "output": text[-2000:], "command": " ".join(cmd)}


# --- the two sides ------------------------------------------------------------------------

class Side:
    def __init__(self, name, bindir, work):
        self.name, self.src = name, os.path.abspath(bindir)
        for tool in TOOLS:
            if not os.access(os.path.join(self.src, tool), os.X_OK):
                sys.exit(f"cache_bench: {self.src}/{tool} is missing (--{name} names a folder "
                         f"holding {', '.join(TOOLS)})")
        # Run copies, so a rebuild while the bench runs does not mix builds.
        self.bindir = os.path.join(work, f"bin-{name}")
        os.makedirs(self.bindir, exist_ok=True)
        for tool in TOOLS:
            shutil.copy2(os.path.join(self.src, tool), os.path.join(self.bindir, tool))
        self.sha = {t: sha256(self.tool(t))[:12] for t in TOOLS}
        help_text = subprocess.run([self.tool("octrender"), "render", "--help"],
                                   capture_output=True, text=True).stdout
        self.has_memory = re.search(r"(?<![\w-])--memory(?![\w-])", help_text) is not None
        build = None
        for d in (self.src, os.path.dirname(self.src)):
            if os.path.exists(os.path.join(d, "CMakeCache.txt")):
                build = d
                break
        self.build_type = build_type(build) if build else "unknown"
        self.source, self.commit = None, "unknown"
        if build:
            with open(os.path.join(build, "CMakeCache.txt")) as f:
                for line in f:
                    if line.startswith("CMAKE_HOME_DIRECTORY:"):
                        self.source = line.split("=", 1)[1].strip()
            if self.source:
                self.commit = git_rev(self.source)

    def rss_floor_mib(self):
        """Peak RSS of `octrender render --help`: the shared libraries and static
        initialisers, before any voxel (OSMesa's LLVM, OpenImageIO's OpenVDB, ...)."""
        p = subprocess.Popen([self.tool("octrender"), "render", "--help"], stdout=subprocess.DEVNULL)
        _, status, ru = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        return ru.ru_maxrss / 1024.0

    def tool(self, name):
        return os.path.join(self.bindir, name)

    def describe(self):
        return {"bin": self.src, "source": self.source, "commit": self.commit,
                "build_type": self.build_type, "sha256_12": self.sha,
                "has_memory_option": self.has_memory, "rss_floor_mib": self.rss_floor_mib()}


# --- the benchmark ------------------------------------------------------------------------

class Bench:
    def __init__(self, args, sides):
        self.args, self.sides = args, sides
        self.run_child = Runner(int(args.as_limit_gib * 2**30))
        self.work, self.out = args.work, args.out
        self.runs = []      # one dict per child run (CSV)
        self.results = {}   # per case
        self.summary = []   # the table
        self.threads = ["-j", str(args.threads)]

    # -- inputs ----------------------------------------------------------------------

    def raw(self, kind, dims, seed=None):
        """A cached octsample volume: (path, octbuild's --dims/--type flags, bytes)."""
        d = os.path.join(self.work, "inputs")
        os.makedirs(d, exist_ok=True)
        name = f"{kind}-{'x'.join(map(str, dims))}" + (f"-s{seed}" if seed is not None else "")
        path, meta = os.path.join(d, name + ".raw"), os.path.join(d, name + ".json")
        nbytes = math.prod(dims)  # uint8
        if os.path.exists(path) and os.path.exists(meta) and os.path.getsize(path) == nbytes:
            with open(meta) as f:
                return path, json.load(f)["flags"], nbytes
        self.need_disk(nbytes, name)
        cmd = [self.sides["new"].tool("octsample"), kind, "--dims", ",".join(map(str, dims)),
               "-o", path] + (["--seed", str(seed)] if seed is not None else []) + \
            force_flag(self.sides["new"].tool("octsample"))
        t = time.time()
        r = self.run_child(cmd)
        if r["rc"] != 0:
            raise RuntimeError(f"octsample failed: {r['output']}")
        # It prints e.g. `marschner-lobb 512x512x512 uint8 -> ml.raw`: the flags for octbuild.
        m = re.search(r"(\d+)x(\d+)x(\d+)\s+(\w+)\s+->", r["output"])
        flags = ["--dims", ",".join(m.group(i) for i in (1, 2, 3)), "--type", m.group(4)]
        lo, hi = uint8_range(path)
        with open(meta, "w") as f:
            json.dump({"flags": flags, "octsample": r["output"].strip(), "command": r["command"],
                       "value_range": [lo, hi]}, f)
        log(f"(generated {path}: {nbytes / MIB:.0f} MiB, values {lo}..{hi}, in "
            f"{time.time() - t:.1f} s)")
        return path, flags, os.path.getsize(path)

    def value_range(self, raw):
        meta = raw[:-4] + ".json"
        with open(meta) as f:
            j = json.load(f)
        if "value_range" not in j:
            j["value_range"] = list(uint8_range(raw))
            with open(meta, "w") as f:
                json.dump(j, f)
        return j["value_range"]

    def surface_range(self, raw):
        """The surface preset's support as rc_bench stores it: [lo + 0.30 (hi - lo), hi]
        of the value range (76:255 on the 4 GiB vessels, narrower ones at small sizes)."""
        lo, hi = self.value_range(raw)
        return f"surface={math.floor(lo + SUPPORT_FROM['surface'] * (hi - lo))}:{hi}"

    def need_disk(self, nbytes, what):
        free = shutil.disk_usage(self.work).free
        if free < nbytes * 1.2 + 2**30:
            raise RuntimeError(f"not enough disk in {self.work} for {what}: {free / 2**30:.1f} GiB "
                               f"free, {nbytes / 2**30:.1f} GiB needed (plus a margin)")

    def build(self, side, label, raw, flags, extra=()):
        """A timed octbuild run writing WORK/octv/LABEL-SIDE-KEY.octv, cached by the
        octbuild binary and the arguments; returns (path, its build record)."""
        d = os.path.join(self.work, "octv")
        os.makedirs(d, exist_ok=True)
        key = hashlib.sha256((side.sha["octbuild"] + " ".join([os.path.basename(raw)] + flags +
                                                              list(extra))).encode()).hexdigest()[:10]
        path = os.path.join(d, f"{label}-{side.name}-{key}.octv")
        meta = path[:-5] + ".json"
        if os.path.exists(path) and os.path.exists(meta):
            with open(meta) as f:
                return path, json.load(f)
        for old in os.listdir(d):  # a stale file of an earlier build of this side
            if old.startswith(f"{label}-{side.name}-"):
                os.remove(os.path.join(d, old))
        self.need_disk(os.path.getsize(raw), label + ".octv")
        rec = self.octbuild(side, raw, flags, extra, path, label, run=0)
        with open(meta, "w") as f:
            json.dump(rec, f)
        return path, rec

    def octbuild(self, side, raw, flags, extra, path, label, run):
        stats = path[:-5] + ".stats.json"
        cmd = [side.tool("octbuild"), raw] + flags + list(extra) + self.threads + [
            "-o", path, "--force", "-q", "--stats-json", stats]
        r = self.run_child(cmd)
        if r["rc"] != 0:
            raise RuntimeError(f"octbuild failed ({r['rc']}): {r['output']}")
        with open(stats) as f:
            j = json.load(f)
        rec = dict(case=label, side=side.name, run=run, what="octbuild", wall_s=r["wall_s"],
                   rss_os_mib=r["rss_os_mib"], rss_json_mib=j.get("peak_rss_mib"),
                   cpu_s=r["cpu_s"], frame0_ms=None, file_mib=j.get("file_bytes", 0) / MIB,
                   command=r["command"])
        self.runs.append(rec)
        hs = self.header["sides"][side.name]
        if "built_from" not in hs:  # the revision octbuild was compiled from, as it records it
            hs["built_from"] = self.info(path).get("provenance", {}).get("git_revision", "unknown")
        log(f"  {label} {side.name} octbuild: {r['wall_s']:.2f} s, {r['rss_os_mib']:.0f} MiB")
        return rec

    def info(self, octv):
        out = subprocess.run([self.sides["new"].tool("octrender"), "info", octv, "--json"],
                             capture_output=True, text=True, check=True).stdout
        return json.loads(out)

    # -- renders ---------------------------------------------------------------------

    def old_path_estimate(self, info, preset):
        """Bytes a binary without a brick cache holds: its blocks with a one-voxel halo at
        17 bytes a voxel (x1.5 for what extraction holds besides, + 256 MiB)."""
        lo, hi = info["value_range"]
        start = lo + SUPPORT_FROM.get(preset, 0.0) * (hi - lo)
        covering = [s for s in info.get("selections", []) if s["lo"] <= start and s["hi"] >= hi]
        if covering:
            s = min(covering, key=lambda s: s["covered_voxels"])
            halo = sum(n * (int(size) + 2) ** 3 for size, n in s["blocks_by_size"].items())
        else:  # octrender derives 8^3 blocks from the min/max nodes: at most all of them
            halo = math.prod(info["dims"]) * (10 / 8) ** 3
        return 1.5 * OLD_BYTES_PER_HALO_VOXEL * halo + 256 * MIB

    def render(self, side, label, octv, preset, size, run, frames=1, orbit=None, memory=None,
               tag="", what="render"):
        """One timed octrender run; returns its record, or one with `skipped`."""
        rec = dict(case=label, side=side.name, run=run, what=what, wall_s=None, rss_os_mib=None,
                   rss_json_mib=None, cpu_s=None, frame0_ms=None, later_ms=None, memory=None,
                   image=None, command="")
        uses_memory = side.has_memory and (memory or self.args.memory)
        if not side.has_memory:
            est = self.old_path_estimate(self.info(octv), preset)
            rec["estimate_gib"] = est / 2**30
            if est > self.args.max_rss_gib * 2**30:
                rec["skipped"] = (f"estimated {est / 2**30:.1f} GiB without a brick cache "
                                  f"> --max-rss-gib {self.args.max_rss_gib:.1f}")
                log(f"  {label} {side.name} {what}: skipped ({rec['skipped']})")
                self.runs.append(rec)
                return rec
        d = os.path.join(self.work, side.name, "images")
        os.makedirs(d, exist_ok=True)
        img = os.path.join(d, f"{label}{tag}_r{run}.png")
        stats = os.path.join(self.work, side.name, f"stats_{label}{tag}_r{run}.json")
        cmd = [side.tool("octrender"), "render", octv, "-o", img, "--method", "rc",
               "--preset", preset, "--size", f"{size}x{size}", "--frames", str(frames),
               "--stats-json", stats, "-q"] + self.threads + full_resolution(side.tool("octrender")) + \
            force_flag(side.tool("octrender"), "render") + keep_alpha(side.tool("octrender"))
        if orbit is not None:
            cmd += ["--orbit", str(orbit)]
        if uses_memory:
            rec["memory"] = memory or self.args.memory
            cmd += ["--memory", str(rec["memory"])]
        r = self.run_child(cmd)
        rec.update(command=r["command"], rc=r["rc"])
        if r["rc"] != 0:
            rec["skipped"] = f"failed with exit code {r['rc']}: {r['output'].strip()[-300:]}"
            log(f"  {label} {side.name} {what}: {rec['skipped']}")
            self.runs.append(rec)
            return rec
        with open(stats) as f:
            j = json.load(f)
        fr = j["frames"]
        rec.update(wall_s=r["wall_s"], rss_os_mib=r["rss_os_mib"], rss_json_mib=j.get("peak_rss_mib"),
                   cpu_s=r["cpu_s"], frame0_ms=fr[0]["wall_ms"],
                   later_ms=median([f["wall_ms"] for f in fr[1:]]) if len(fr) > 1 else None,
                   setup_ms=j.get("open_ms", 0) + j.get("extract_ms", 0),
                   bytes_held_mib=j.get("bytes_held", 0) / MIB, selection=j.get("selection", ""),
                   image=img if frames == 1 else img[:-4] + "_0000.png")
        self.runs.append(rec)
        later = f", later frames {rec['later_ms']:.0f} ms" if rec["later_ms"] is not None else ""
        log(f"  {label} {side.name} {what}: {r['wall_s']:.2f} s process, frame 0 "
            f"{rec['frame0_ms']:.0f} ms{later}, {r['rss_os_mib']:.0f} MiB"
            + (f" (--memory {rec['memory']})" if rec["memory"] else ""))
        return rec

    def compare(self, a, b):
        if not a or not b or not os.path.exists(a) or not os.path.exists(b):
            return None
        out = subprocess.run([self.sides["new"].tool("octrender"), "compare", a, b, "--json"],
                             capture_output=True, text=True)
        return json.loads(out.stdout) if out.returncode == 0 else None

    def interleaved(self, fn):
        """fn(side, run) for run 0..N-1, old then new within each run."""
        out = {"old": [], "new": []}
        for i in range(self.args.runs):
            for name in ("old", "new"):
                out[name].append(fn(self.sides[name], i))
        return out

    # -- summary rows ------------------------------------------------------------------

    def row(self, case, figure, old, new, target=None, target_value=None, lower_is_better=True,
            digits=1):
        ratio = new / old if (old and new is not None) else None
        met = None
        if target_value is not None and new is not None:
            met = new <= target_value if lower_is_better else new >= target_value
        self.summary.append(dict(case=case, figure=figure, old=old, new=new, new_over_old=ratio,
                                 target=target or "", target_value=target_value,
                                 new_over_target=(new / target_value if target_value and new is not None
                                                  else None),
                                 met=met, digits=digits))

    @staticmethod
    def med(recs, key):
        return median([r.get(key) for r in recs if not r.get("skipped")])

    # -- cases -------------------------------------------------------------------------

    def case_ml512(self):
        n = self.args.ml_size
        label = "ml512"
        raw, flags, nbytes = self.raw("marschner-lobb", (n, n, n))
        extra = self.ramp_range(raw, flags)
        log(f"ml512: Marschner-Lobb {n}^3, ramp, 512x512, {self.args.runs} runs")
        builds, renders = {"old": [], "new": []}, {"old": [], "new": []}
        for i in range(self.args.runs):
            paths = {}
            for name in ("old", "new"):
                side = self.sides[name]
                paths[name] = os.path.join(self.work, name, "ml512.octv")
                os.makedirs(os.path.dirname(paths[name]), exist_ok=True)
                builds[name].append(self.octbuild(side, raw, flags, extra, paths[name], label, i))
            for name in ("old", "new"):
                renders[name].append(self.render(self.sides[name], label, paths[name], "ramp", 512, i))
        res = {"dims": [n] * 3, "raw_mib": nbytes / MIB, "builds": builds, "renders": renders}
        c = f"ml512 ({n}^3)"
        b = {s: self.med(builds[s], "wall_s") for s in builds}
        w = {s: self.med(renders[s], "wall_s") for s in renders}
        ff = {s: (w[s] / b[s] if w[s] and b[s] else None) for s in w}
        self.row(c, "peak RSS MiB (rusage)", self.med(renders["old"], "rss_os_mib"),
                 self.med(renders["new"], "rss_os_mib"), f"<= raw + 256 = {nbytes / MIB + 256:.0f}",
                 nbytes / MIB + 256, digits=0)
        self.row(c, "peak RSS MiB (stats-json)", self.med(renders["old"], "rss_json_mib"),
                 self.med(renders["new"], "rss_json_mib"), digits=0)
        self.row(c, "octbuild wall s", b["old"], b["new"], digits=2)
        self.row(c, "first frame: process wall s", w["old"], w["new"], digits=2)
        self.row(c, "first frame: frames[0].wall_ms", self.med(renders["old"], "frame0_ms"),
                 self.med(renders["new"], "frame0_ms"), digits=0)
        self.row(c, "first frame wall / octbuild wall", ff["old"], ff["new"], "<= 3", 3.0, digits=2)
        self.image_row(c, renders)
        self.results["ml512"] = res

    def image_row(self, c, renders):
        a = [r for r in renders["old"] if not r.get("skipped")]
        b = [r for r in renders["new"] if not r.get("skipped")]
        if a and b:
            cmp = self.compare(a[0]["image"], b[0]["image"])
            if cmp:
                self.row(c, "image old vs new: max_abs (info)", None, cmp["max_abs"], digits=4)
                return cmp
        return None

    def ramp_range(self, raw, flags):
        """--ramp-range: a stored selection over the whole value range, so the ramp is
        covered by a stored selection instead of one derived from the min/max nodes."""
        return ["--range", "ramp=0:255"] if self.args.ramp_range else []

    def case_vessels4g(self):
        dims, size = self.args.vessels_dims, self.args.vessels_size
        label = "vessels4g"
        raw, flags, nbytes = self.raw("vessels", dims, seed=7)
        log(f"vessels4g: vessels {'x'.join(map(str, dims))}, surface, {size}x{size}, "
            f"{self.args.runs} runs")
        octv, brec = {}, {}
        for name in ("old", "new"):
            octv[name], brec[name] = self.build(self.sides[name], label, raw, flags,
                                                ["--range", VESSELS_RANGE])
        first = self.interleaved(lambda s, i: self.render(s, label, octv[s.name], "surface", size, i))
        turn = self.interleaved(lambda s, i: self.render(s, label, octv[s.name], "surface", size, i,
                                                         frames=4, orbit=40, tag="_turn",
                                                         what="turntable"))
        c = f"vessels4g ({'x'.join(map(str, dims))}, {size}^2)"
        full = tuple(dims) == (2048, 2048, 1024) and size == 1024
        note = "" if full else " (set for 2048x2048x1024 at 1024^2)"
        self.row(c, "first frame: process wall s", self.med(first["old"], "wall_s"),
                 self.med(first["new"], "wall_s"), "<= 5" + note, 5.0, digits=2)
        self.row(c, "first frame: frames[0].wall_ms", self.med(first["old"], "frame0_ms"),
                 self.med(first["new"], "frame0_ms"), digits=0)
        self.row(c, "peak RSS MiB (rusage)", self.med(first["old"], "rss_os_mib"),
                 self.med(first["new"], "rss_os_mib"), "<= 1536" + note, 1536, digits=0)
        self.row(c, "peak RSS MiB (stats-json)", self.med(first["old"], "rss_json_mib"),
                 self.med(first["new"], "rss_json_mib"), digits=0)
        lo = self.med(turn["old"], "later_ms")
        self.row(c, "later frames: median of frames 1..3 wall_ms", lo,
                 self.med(turn["new"], "later_ms"), "<= old", lo, digits=0)
        self.row(c, "octbuild wall s (one build)", brec["old"]["wall_s"], brec["new"]["wall_s"],
                 digits=2)
        self.image_row(c, first)
        self.results["vessels4g"] = {"dims": list(dims), "size": size, "raw_mib": nbytes / MIB,
                                     "builds": brec, "first": first, "turntable": turn}

    def case_dense4g(self):
        n, mem = self.args.dense_size, self.args.dense_memory
        label = "dense4g"
        raw, flags, nbytes = self.raw("marschner-lobb", (n, n, n))
        full_mem = self.args.dense_full_memory or int(2 * nbytes / 1e6 + 256)
        log(f"dense4g: Marschner-Lobb {n}^3 ({nbytes / 2**30:.2f} GiB), ramp, 512x512, "
            f"--memory {mem} against --memory {full_mem}")
        new, old = self.sides["new"], self.sides["old"]
        extra = self.ramp_range(raw, flags)
        octv_new, _ = self.build(new, label, raw, flags, extra)
        # The old side's file only when the old path would be run at all (disk).
        est = self.old_path_estimate(self.info(octv_new), "ramp")
        octv_old = None
        if old.has_memory or est <= self.args.max_rss_gib * 2**30:
            octv_old, _ = self.build(old, label, raw, flags, extra)
        runs = {"old": [], "new": []}
        for i in range(self.args.runs):
            if octv_old:
                runs["old"].append(self.render(old, label, octv_old, "ramp", 512, i))
            else:
                runs["old"].append(self.render(old, label, octv_new, "ramp", 512, i))  # skipped
            runs["new"].append(self.render(new, label, octv_new, "ramp", 512, i, memory=mem,
                                           tag=f"_m{mem}"))
        fullrun = self.render(new, label, octv_new, "ramp", 512, 0, memory=full_mem,
                              tag=f"_m{full_mem}", what="render, full budget")
        budget = [r for r in runs["new"] if not r.get("skipped")]
        cmp = self.compare(budget[0]["image"], fullrun.get("image")) if budget else None
        c = f"dense4g ({n}^3, --memory {mem})"
        if not new.has_memory:
            c += " [new has no --memory]"
        self.row(c, "peak RSS MiB (rusage)", self.med(runs["old"], "rss_os_mib"),
                 self.med(runs["new"], "rss_os_mib"), "< 1536", 1536, digits=0)
        self.row(c, "peak RSS MiB (stats-json)", self.med(runs["old"], "rss_json_mib"),
                 self.med(runs["new"], "rss_json_mib"), digits=0)
        self.row(c, "first frame: process wall s", self.med(runs["old"], "wall_s"),
                 self.med(runs["new"], "wall_s"), digits=2)
        self.row(c, "first frame: frames[0].wall_ms", self.med(runs["old"], "frame0_ms"),
                 self.med(runs["new"], "frame0_ms"), digits=0)
        self.row(c, f"full budget (--memory {full_mem}): peak RSS MiB", None,
                 fullrun.get("rss_os_mib"), digits=0)
        self.row(c, f"image vs --memory {full_mem}: max_abs", None,
                 cmp["max_abs"] if cmp else None, "= 0", 0.0, digits=4)
        self.results["dense4g"] = {"dims": [n] * 3, "raw_mib": nbytes / MIB, "memory": mem,
                                   "full_memory": full_mem, "renders": runs, "full": fullrun,
                                   "compare": cmp, "old_estimate_gib": est / 2**30}

    def case_ch2(self):
        if not os.path.exists(CH2):
            log(f"(skipping ch2: {CH2} is missing; apt install mricron-data)")
            return
        a = self.args
        rc_args = argparse.Namespace(azimuth=30.0, elevation=20.0, frames=a.ch2_frames, orbit=360.0,
                                     threads=a.threads)
        log(f"ch2: surface and translucent, 512x512, orbit of {a.ch2_frames} frames, "
            f"{a.runs} runs")
        octv, work = {}, {}
        for name, side in self.sides.items():
            work[name] = os.path.join(self.work, name, "ch2")
            os.makedirs(work[name], exist_ok=True)
            octv[name] = rc_bench.prepare("ch2", side.bindir, work[name], log)
        res = {}
        for preset in ("surface", "translucent"):
            runs = {"old": [], "new": []}
            for i in range(a.runs):
                for name, side in self.sides.items():
                    extra = ["--memory", str(a.memory)] if (side.has_memory and a.memory) else []
                    r = rc_bench.render_run(side.tool("octrender"), octv[name], preset, 512, "rc",
                                            rc_args, work[name], f"ch2-{preset}-r{i}", extra)
                    rec = dict(case="ch2", side=name, run=i, what=f"orbit {preset}",
                               wall_s=r["run_s"], rss_os_mib=None, rss_json_mib=r["peak_rss_mib"],
                               frame0_ms=None, later_ms=r["wall_ms"], setup_ms=r["setup_ms"],
                               image=r["image"], command=r["command"])
                    self.runs.append(rec)
                    runs[name].append(rec)
                    log(f"  ch2 {preset} {name}: {r['wall_ms']:.1f} ms/frame median, setup "
                        f"{r['setup_ms']:.0f} ms, {r['peak_rss_mib']:.0f} MiB")
            c = f"ch2 {preset} (512^2)"
            lo = self.med(runs["old"], "later_ms")
            self.row(c, f"ms/frame (median of {a.ch2_frames}-frame orbit)", lo,
                     self.med(runs["new"], "later_ms"), "<= old", lo, digits=1)
            self.row(c, "setup ms (open + extract)", self.med(runs["old"], "setup_ms"),
                     self.med(runs["new"], "setup_ms"), digits=0)
            self.row(c, "peak RSS MiB (stats-json)", self.med(runs["old"], "rss_json_mib"),
                     self.med(runs["new"], "rss_json_mib"), digits=0)
            self.image_row(c, runs)
            res[preset] = runs
        self.results["ch2"] = res

    @staticmethod
    def sparse_dims(n):
        """Vessels in a 2:2:1 box (as the 4 GiB case) of about n^3 voxels."""
        if n >= 1600:
            return (2048, 2048, 1024)
        m = max(8, int(round(n / 4 ** (1 / 3) / 8)) * 8)
        return (2 * m, 2 * m, m)

    def case_chart(self):
        sizes = self.args.chart_sizes
        log(f"chart: sizes {', '.join(f'{n}^3' for n in sizes)}, dense and sparse, 512x512, "
            f"{self.args.runs} runs")
        points = []
        for n in sizes:
            for kind in ("dense", "sparse"):
                if kind == "dense":
                    dims, preset, extra = (n, n, n), "ramp", None
                    raw, flags, nbytes = self.raw("marschner-lobb", dims)
                    extra = self.ramp_range(raw, flags)
                    label = "dense4g" if n == 1600 else f"ml{n}"   # shares dense4g's file
                else:
                    dims, preset = self.sparse_dims(n), "surface"
                    raw, flags, nbytes = self.raw("vessels", dims, seed=7)
                    extra = ["--range", self.surface_range(raw)]
                    label = "vessels4g" if dims == (2048, 2048, 1024) else f"vessels{n}"
                octv, brec = {}, {}
                for name in ("new", "old"):
                    side = self.sides[name]
                    if name == "old" and not side.has_memory:
                        est = self.old_path_estimate(self.info(octv["new"]), preset)
                        if est > self.args.max_rss_gib * 2**30:
                            octv["old"], brec["old"] = octv["new"], None  # the render is skipped
                            continue
                    octv[name], brec[name] = self.build(side, label, raw, flags, extra)
                recs = self.interleaved(lambda s, i: self.render(s, f"chart-{kind}{n}", octv[s.name],
                                                                 preset, 512, i))
                p = {"n": n, "kind": kind, "dims": list(dims), "voxels": math.prod(dims),
                     "raw_mib": nbytes / MIB}
                for s in ("old", "new"):
                    p[f"{s}_wall_s"] = self.med(recs[s], "wall_s")
                    p[f"{s}_frame0_ms"] = self.med(recs[s], "frame0_ms")
                    p[f"{s}_rss_mib"] = self.med(recs[s], "rss_os_mib")
                    p[f"{s}_octbuild_s"] = brec[s]["wall_s"] if brec.get(s) else None
                    skipped = [r["skipped"] for r in recs[s] if r.get("skipped")]
                    p[f"{s}_skipped"] = skipped[0] if skipped else ""
                points.append(p)
        self.results["chart"] = points
        for p in points:
            c = f"chart {p['kind']} {'x'.join(map(str, p['dims']))}"
            self.row(c, "first frame: process wall s", p["old_wall_s"], p["new_wall_s"], digits=2)
            self.row(c, "peak RSS MiB (rusage)", p["old_rss_mib"], p["new_rss_mib"], digits=0)
        self.chart(points)

    def chart(self, points):
        try:
            import matplotlib
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
            from matplotlib import ticker
        except ImportError:
            log("(no chart: matplotlib is missing; apt install python3-matplotlib)")
            return
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
        style = {("dense", "old"): ("tab:blue", "-", "o"), ("dense", "new"): ("tab:orange", "-", "o"),
                 ("sparse", "old"): ("tab:blue", "--", "s"), ("sparse", "new"): ("tab:orange", "--", "s")}
        for ax, key, ylabel in ((axes[0], "wall_s", "first frame: octrender process wall (s)"),
                                (axes[1], "rss_mib", "octrender peak RSS (MiB)")):
            for (kind, side), (colour, ls, marker) in style.items():
                pts = [p for p in points if p["kind"] == kind and p[f"{side}_{key}"] is not None]
                if pts:
                    ax.plot([p["voxels"] for p in pts], [p[f"{side}_{key}"] for p in pts],
                            color=colour, ls=ls, marker=marker,
                            label=f"{kind} ({'Marschner-Lobb, ramp' if kind == 'dense' else 'vessels, surface'}), {side}")
                for p in points:
                    if p["kind"] == kind and p[f"{side}_skipped"]:
                        ax.text(p["voxels"], 0.02 if kind == "dense" else 0.5,
                                f"{kind} {side}: skipped", transform=ax.get_xaxis_transform(),
                                fontsize=7, rotation=90, va="bottom", ha="center", color=colour)
            dense = [p for p in points if p["kind"] == "dense"]
            if key == "rss_mib" and dense:
                ax.plot([p["voxels"] for p in dense], [p["raw_mib"] + 256 for p in dense],
                        color="grey", ls=":", label="target (dense): raw + 256 MiB")
            if key == "rss_mib":
                floor = self.header["sides"]["new"].get("rss_floor_mib")
                if floor:
                    ax.axhline(floor, color="black", ls=":", lw=0.8,
                               label=f"RSS of `octrender render --help` (new): {floor:.0f} MiB")
            if key == "wall_s":
                pts = [p for p in dense if p["new_octbuild_s"]]
                if pts:
                    ax.plot([p["voxels"] for p in pts], [3 * p["new_octbuild_s"] for p in pts],
                            color="grey", ls=":", label="target (dense): 3 x octbuild (new)")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xticks([p["voxels"] for p in dense], [f"{p['n']}^3" for p in dense])
            ax.xaxis.set_minor_locator(ticker.NullLocator())
            ax.yaxis.set_major_locator(ticker.LogLocator(subs=(1, 2, 5)))
            ax.yaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
            ax.yaxis.set_minor_locator(ticker.NullLocator())
            ax.set_xlabel("voxels (dense: N^3; sparse: a 2:2:1 box of about as many)")
            ax.set_ylabel(ylabel)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
        h = self.header
        fig.suptitle(f"octrender first frame, old vs new path: 512x512, {self.args.threads} threads, "
                     f"median of {self.args.runs}\nold {h['sides']['old']['commit']}, "
                     f"new {h['sides']['new']['commit']}; {h['date']}", fontsize=9)
        fig.tight_layout()
        path = os.path.join(self.out, "cache_bench_chart.png")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        self.chart_path = path

    # -- output ------------------------------------------------------------------------

    def print_table(self):
        def f(x, d):
            if x is None:
                return "n/a"
            if isinstance(x, bool):
                return str(x)
            return f"{x:.{d}f}"

        print("\n## Figures against the targets (new / old and new / target: lower is better)\n")
        print("| case | figure | old | new | new / old | target | new / target | |")
        print("| --- | --- | ---: | ---: | ---: | --- | ---: | --- |")
        for r in self.summary:
            met = "" if r["met"] is None else ("met" if r["met"] else "**missed**")
            if r["met"] is False and r["target"] == "<= old" and r["new_over_target"] <= 1.05:
                met = "missed, within 5%"
            print(f"| {r['case']} | {r['figure']} | {f(r['old'], r['digits'])} | "
                  f"{f(r['new'], r['digits'])} | {f(r['new_over_old'], 2)} | {r['target']} | "
                  f"{f(r['new_over_target'], 2)} | {met} |")
        skipped = sorted({(r["case"], r["side"], r["skipped"]) for r in self.runs if r.get("skipped")})
        if skipped:
            print("\nSkipped or failed (n/a above):")
            for case, side, why in skipped:
                print(f"- {case}, {side}: {why}")
        built = [f"{n} {d['built_from']}" for n, d in self.header["sides"].items() if d.get("built_from")]
        if built:
            print(f"\nRevision each side's octbuild was compiled from (its files' provenance): "
                  f"{', '.join(built)}")
        sel = sorted({(r["case"], r["side"], r.get("selection")) for r in self.runs
                      if r.get("selection") and r["run"] == 0})
        if sel:
            print("\nSelections octrender rendered:")
            for case, side, s in sel:
                print(f"- {case}, {side}: {s}")

    def write(self):
        fields = ["case", "side", "run", "what", "wall_s", "frame0_ms", "later_ms", "rss_os_mib",
                  "rss_json_mib", "cpu_s", "setup_ms", "bytes_held_mib", "file_mib", "memory",
                  "estimate_gib", "skipped", "image", "command"]
        with open(os.path.join(self.out, "cache_bench_runs.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
            w.writeheader()
            w.writerows(self.runs)
        with open(os.path.join(self.out, "cache_bench_summary.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=["case", "figure", "old", "new", "new_over_old", "target",
                                              "target_value", "new_over_target", "met"],
                               extrasaction="ignore")
            w.writeheader()
            w.writerows(self.summary)
        with open(os.path.join(self.out, "cache_bench.json"), "w") as f:
            json.dump({"header": self.header, "summary": self.summary, "results": self.results,
                       "runs": self.runs}, f, indent=1, default=str)


def uint8_range(path):
    """Smallest and largest byte of a file, at memchr speed (bytes.find per value)."""
    lo, hi = 255, 0
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(64 * MIB), b""):
            hi = next((v for v in range(255, hi, -1) if chunk.find(bytes([v])) >= 0), hi)
            lo = next((v for v in range(0, lo) if chunk.find(bytes([v])) >= 0), lo)
    return lo, hi


def parse_dims(text):
    dims = tuple(int(x) for x in re.split(r"[,x]", text))
    if len(dims) != 3 or min(dims) < 1:
        raise argparse.ArgumentTypeError(f"'{text}': expected X,Y,Z")
    return dims


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--old", required=True, metavar="BIN_DIR",
                    help="folder holding the old path's octbuild, octrender, octsample")
    ap.add_argument("--new", default=os.path.join(root, "build", "bin"), metavar="BIN_DIR",
                    help="folder holding the new path's tools (default: this tree's build/bin)")
    ap.add_argument("--cases", default=None,
                    help=f"comma-separated, of: {', '.join(ALL_CASES)} (default: all; "
                         f"--quick: {','.join(QUICK_CASES)})")
    ap.add_argument("--runs", type=int, default=None, help="runs per measurement (default 3; --quick 1)")
    ap.add_argument("--quick", action="store_true", help="small sizes, for a look in minutes")
    ap.add_argument("--work", default=os.path.join(tempfile.gettempdir(),
                                                   f"octvol-cache-bench-{getpass.getuser()}"),
                    help="cached inputs and scratch (full run: ~15 GB of disk)")
    ap.add_argument("--out", default=None,
                    help="results folder (default bench/results/cache-YYYYmmdd-HHMMSS)")
    ap.add_argument("--threads", type=int, default=os.cpu_count(),
                    help="-j for octbuild and octrender (default: every core)")
    ap.add_argument("--memory", type=int, default=None, metavar="MB",
                    help="--memory for the new binary in every case but dense4g (default: none, "
                         "its default budget)")
    ap.add_argument("--ml-size", type=int, default=None, help="ml512's edge (default 512; --quick 256)")
    ap.add_argument("--vessels-dims", type=parse_dims, default=None,
                    help="vessels4g's dims (default 2048,2048,1024; --quick 512,512,256)")
    ap.add_argument("--vessels-size", type=int, default=None,
                    help="vessels4g's image side (default 1024; --quick 512)")
    ap.add_argument("--dense-size", type=int, default=None, help="dense4g's edge (default 1600; --quick 160)")
    ap.add_argument("--dense-memory", type=int, default=None, metavar="MB",
                    help="dense4g's budget (default 1024; --quick 1)")
    ap.add_argument("--dense-full-memory", type=int, default=None, metavar="MB",
                    help="dense4g's budget that holds everything (default 2 x raw MB + 256)")
    ap.add_argument("--ch2-frames", type=int, default=None, help="ch2's orbit (default 12; --quick 4)")
    ap.add_argument("--chart-sizes", default=None,
                    help="edges of the dense volumes (default 64,128,256,512,1024,1600; "
                         "--quick 64,128,256)")
    ap.add_argument("--ramp-range", action="store_true",
                    help="build the Marschner-Lobb files with --range ramp=0:255 (by default they "
                         "get octbuild's default selection, [1,255], which the ramp's support [0,255] "
                         "exceeds, so octrender derives 8^3 blocks from the min/max nodes)")
    ap.add_argument("--max-rss-gib", type=float, default=0.8 * meminfo("MemAvailable") / 2**30,
                    help="skip a run of a binary without --memory estimated above this "
                         "(default: 80%% of MemAvailable at start)")
    ap.add_argument("--as-limit-gib", type=float, default=0.9 * meminfo("MemTotal") / 2**30,
                    help="address-space limit (RLIMIT_AS) for every child; 0: none "
                         "(default: 90%% of MemTotal)")
    a = ap.parse_args()
    q = a.quick
    a.runs = a.runs or (1 if q else 3)
    a.ml_size = a.ml_size or (256 if q else 512)
    a.vessels_dims = a.vessels_dims or ((512, 512, 256) if q else (2048, 2048, 1024))
    a.vessels_size = a.vessels_size or (512 if q else 1024)
    a.dense_size = a.dense_size or (160 if q else 1600)
    a.dense_memory = a.dense_memory or (1 if q else 1024)
    a.ch2_frames = a.ch2_frames or (4 if q else 12)
    a.chart_sizes = [int(x) for x in (a.chart_sizes or ("64,128,256" if q else
                                                        "64,128,256,512,1024,1600")).split(",")]
    cases = [c.strip() for c in (a.cases or ",".join(QUICK_CASES if q else ALL_CASES)).split(",")
             if c.strip()]
    for c in cases:
        if c not in ALL_CASES:
            sys.exit(f"cache_bench: unknown case '{c}' (expected some of {', '.join(ALL_CASES)})")
    if a.runs < 1 or a.threads < 1 or a.ch2_frames < 1:
        sys.exit("cache_bench: --runs, --threads and --ch2-frames must be at least 1")
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    a.out = a.out or os.path.join(root, "bench", "results", f"cache-{stamp}")
    os.makedirs(a.out, exist_ok=True)
    os.makedirs(a.work, exist_ok=True)
    sides = {"old": Side("old", a.old, a.work), "new": Side("new", a.new, a.work)}
    b = Bench(a, sides)
    b.header = {"machine": machine(), "date": datetime.datetime.now().isoformat(timespec="seconds"),
                "bench_commit": git_rev(root), "threads": a.threads, "runs": a.runs, "quick": q,
                "cases": cases, "args": {k: v for k, v in vars(a).items()},
                "sides": {n: s.describe() for n, s in sides.items()}}
    started = time.time()
    print(f"# Brick-cache benchmark (issue 11)\nmachine: {b.header['machine']}\n"
          f"threads: {a.threads}; runs: {a.runs} (median), old and new interleaved"
          f"{'; --quick' if q else ''}")
    for n, s in sides.items():
        d = b.header["sides"][n]
        print(f"{n}: {s.src} — commit {s.commit}, build {s.build_type}, octrender "
              f"{s.sha['octrender']}, --memory {'supported' if s.has_memory else 'not supported'}; "
              f"RSS of `octrender render --help`: {d['rss_floor_mib']:.0f} MiB")
    print(f"work: {a.work}\nout: {a.out}")
    for c in cases:
        t = time.time()
        try:
            getattr(b, "case_" + c)()
        except (RuntimeError, subprocess.CalledProcessError, OSError) as e:
            log(f"{c}: FAILED: {e}")
            b.results[c] = {"error": str(e)}
        log(f"({c}: {time.time() - t:.0f} s)")
    b.header["seconds"] = time.time() - started
    b.header["load_at_end"] = " ".join(open("/proc/loadavg").read().split()[:3])
    b.print_table()
    b.write()
    du = sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(a.work) for f in fs)
    print(f"\nresults: {a.out}/cache_bench.json, cache_bench_runs.csv, cache_bench_summary.csv"
          + (", cache_bench_chart.png" if getattr(b, "chart_path", None) else ""))
    print(f"total {b.header['seconds']:.0f} s; work folder {du / 2**30:.2f} GiB (cached for the "
          f"next run; delete {a.work} when done); load average at the end {b.header['load_at_end']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

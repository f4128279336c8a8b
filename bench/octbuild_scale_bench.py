#!/usr/bin/env python3
"""octbuild at input sizes beyond memory (issue 18): throughput, phases, peak RSS,
file size and temporary disk space, two or more builds raced side by side.

For each input (by default 4, 16, 32 and 64 GiB of sparse synthetic vessels and a
32 GiB dense Marschner-Lobb volume, uint8) it generates the raw file into --work,
runs every build's octbuild on it --runs times, interleaved (run r takes the builds
in the order given, run r+1 in reverse), each run after a cold cache (sync, then 3
written to /proc/sys/vm/drop_caches: root only), and prints one table per input and
a summary. Per run: octbuild's --stats-json total and the process's wall time, MB/s
(input bytes / total seconds / 1e6), every phase (read, octree, select, compress,
write, reduce), the write phase's share of the total, peak RSS (/usr/bin/time -v),
the file's size, and the disk space taken beyond the output while it ran
(temporaries: free space sampled every 0.1 s with statvfs, since scratch files may
have no name; octbuild runs with TMPDIR=--work, so its temporaries land there).

Usage: bench/octbuild_scale_bench.py [--bin NAME=DIR ...] [--inputs SPEC,...]
       [--runs 1] [--work DIR] [--keep-inputs] [--warm] [--threads N]
       [--json FILE] [--chart FILE.png]

Targets (issue 18): >= 400 MB/s at every size; peak RSS < 1 GiB at every size; the
write phase <= 10% of the total. Not a test: it reports, it asserts nothing.
"""
from benchlib import build_type, force_flag, git_rev, machine
import argparse
import datetime
import json
import os
import statistics
import signal
import subprocess
import sys
import threading
import time

GIB = 2**30
MIB = 2**20
ML_SLAB = 256  # Marschner-Lobb is generated this many slices deep, then tiled in z
DEFAULT_INPUTS = ("vessels:4096x4096x256,vessels:4096x4096x1024,vessels:4096x4096x2048,"
                  "vessels:4096x4096x4096,ml:4096x4096x2048")
PHASES = ("read", "octree", "select", "compress", "write", "reduce")
TARGET_MB_S, TARGET_RSS_MIB, TARGET_WRITE_SHARE = 400.0, 1024.0, 0.10

EPILOG = """\
Inputs: KIND:XxYxZ, KIND vessels (octsample vessels --seed 3, built with
--range surface=76:255) or ml (Marschner-Lobb, built with octbuild's default
selection). octsample's Marschner-Lobb is slow (~22 s per GiB), so an ml input
deeper than 256 slices is generated at XxYx256 once and tiled in z by copies of
that slab: Z must then be a multiple of 256. Inputs are generated one at a time
into --work (its free space checked first: the input plus --margin-gib), reused
when a file of the right size is already there, and deleted after their runs
unless --keep-inputs. The first --bin's octsample generates them.

Examples:
  bench/octbuild_scale_bench.py --bin before=/tmp/base18/bin --bin after=build/bin \\
      --work /data/scale-work --json scale.json --chart scale.png
      # the default set: ~35 minutes with two builds; the largest input + ~3 GiB of disk
  bench/octbuild_scale_bench.py --bin after=build/bin --inputs vessels:4096x4096x256 --runs 3
  bench/octbuild_scale_bench.py --bin a=/tmp/a/bin --bin b=/tmp/b/bin --warm \\
      --inputs vessels:256x256x128,ml:256x256x512 --runs 2 --work /tmp/scale-work
      # a smoke test: seconds
"""


def log(msg):
    print(msg, file=sys.stderr, flush=True)


# ---- Inputs -------------------------------------------------------------------------

class Input:
    def __init__(self, spec):
        try:
            kind, dims = spec.split(":", 1)
            self.dims = tuple(int(v) for v in dims.lower().split("x"))
            if len(self.dims) != 3 or min(self.dims) < 1:
                raise ValueError
        except ValueError:
            raise SystemExit(f"octbuild_scale_bench: bad input '{spec}': expected KIND:XxYxZ, "
                             "e.g. vessels:4096x4096x256")
        kind = {"marschner-lobb": "ml"}.get(kind, kind)
        if kind not in ("vessels", "ml"):
            raise SystemExit(f"octbuild_scale_bench: bad input '{spec}': KIND is vessels or ml")
        self.kind, self.spec = kind, spec
        x, y, z = self.dims
        self.bytes = x * y * z
        self.slab = min(z, ML_SLAB)
        self.tiles = z // self.slab
        if kind == "ml" and z % self.slab:
            raise SystemExit(f"octbuild_scale_bench: bad input '{spec}': an ml input deeper than "
                             f"{ML_SLAB} slices is tiled from a {x}x{y}x{ML_SLAB} slab, so Z must be "
                             f"a multiple of {ML_SLAB}")
        if kind == "vessels":
            self.label = f"vessels {x}x{y}x{z} (sparse)"
            self.file = f"vessels_{x}x{y}x{z}_seed3.raw"
            self.build_args = ["--range", "surface=76:255"]
        else:
            self.label = (f"Marschner-Lobb {x}x{y}x{self.slab} tiled {self.tiles}x in z (dense)"
                          if self.tiles > 1 else f"Marschner-Lobb {x}x{y}x{z} (dense)")
            self.file = f"ml_{x}x{y}x{z}_slab{self.slab}.raw"
            self.build_args = []
        self.dims_arg = ",".join(str(v) for v in self.dims)

    def gib(self):
        return self.bytes / GIB


def free_bytes(path):
    st = os.statvfs(path)
    return st.f_bavail * st.f_frsize


def append_copies(path, slab_bytes, copies):
    """Extend PATH (slab_bytes long) by `copies` copies of its own first slab_bytes."""
    with open(path, "r+b") as f:
        fd = f.fileno()
        for k in range(1, copies + 1):
            src, dst, left = 0, k * slab_bytes, slab_bytes
            try:
                while left:
                    n = os.copy_file_range(fd, fd, min(left, 1 << 30), src, dst)
                    if n <= 0:
                        raise OSError("copy_file_range copied nothing")
                    src, dst, left = src + n, dst + n, left - n
            except OSError:  # no in-kernel copy here: read and write
                while left:
                    chunk = os.pread(fd, min(left, 64 * MIB), src)
                    os.pwrite(fd, chunk, dst)
                    src, dst, left = src + len(chunk), dst + len(chunk), left - len(chunk)


def present(inp, work):
    path = os.path.join(work, inp.file)
    return os.path.exists(path) and os.path.getsize(path) == inp.bytes


def check_space(work, need, what):
    free = free_bytes(work)
    if free < need:
        raise SystemExit(f"octbuild_scale_bench: not enough disk in {work}: {free / GIB:.1f} GiB free, "
                         f"{need / GIB:.1f} GiB needed for {what}; free some, or pass another --work")


def generate(cmd):
    p = subprocess.run(cmd)
    if p.returncode != 0:
        raise SystemExit(f"octbuild_scale_bench: generating an input failed (exit {p.returncode}): "
                         + " ".join(cmd))


def prepare_input(inp, octsample, work, margin_gib):
    """Generate inp's raw file in work unless one of the right size is there; returns
    what happened, for the results."""
    path = os.path.join(work, inp.file)
    part = path[:-len(".raw")] + ".part.raw"  # octsample wants a .raw name
    if os.path.exists(part):
        os.remove(part)
    if present(inp, work):
        log(f"reusing {path} ({inp.gib():.2f} GiB, already in --work)")
        return {"path": path, "reused": True, "generate_s": 0.0}
    if os.path.exists(path):
        os.remove(path)
    check_space(work, inp.bytes + margin_gib * GIB,
                f"{inp.label} (the {inp.gib():.1f} GiB input + {margin_gib:g} GiB for the output "
                "and temporaries)")
    x, y, z = inp.dims
    t0 = time.monotonic()
    if inp.kind == "vessels":
        log(f"generating {inp.label} -> {path}")
        generate([octsample, "vessels", "--seed", "3", "--dims", inp.dims_arg, "-o", part, "-q"]
                 + force_flag(octsample))
    else:
        log(f"generating Marschner-Lobb {x}x{y}x{inp.slab} -> {part}"
            + (f", then tiling it {inp.tiles}x in z" if inp.tiles > 1 else ""))
        generate([octsample, "marschner-lobb", "--dims", f"{x},{y},{inp.slab}", "-o", part, "-q"]
                 + force_flag(octsample))
        append_copies(part, x * y * inp.slab, inp.tiles - 1)
    os.replace(part, path)
    if os.path.getsize(path) != inp.bytes:
        raise SystemExit(f"octbuild_scale_bench: {path} holds {os.path.getsize(path)} bytes, "
                         f"expected {inp.bytes}")
    dt = time.monotonic() - t0
    log(f"  generated in {dt:.1f} s")
    return {"path": path, "reused": False, "generate_s": dt}


# ---- Builds -------------------------------------------------------------------------

class Bin:
    def __init__(self, name, folder):
        self.name, self.dir = name, os.path.abspath(folder)
        self.octbuild = os.path.join(self.dir, "octbuild")
        self.octsample = os.path.join(self.dir, "octsample")
        if not os.access(self.octbuild, os.X_OK):
            raise SystemExit(f"octbuild_scale_bench: --bin {name}={folder}: no executable octbuild "
                             f"in {self.dir}")
        build = None
        for d in (self.dir, os.path.dirname(self.dir)):
            if os.path.exists(os.path.join(d, "CMakeCache.txt")):
                build = d
                break
        self.build_type = build_type(build) if build else "unknown"
        self.source_commit = "unknown"
        if build:
            with open(os.path.join(build, "CMakeCache.txt")) as f:
                for line in f:
                    if line.startswith("CMAKE_HOME_DIRECTORY:"):
                        self.source_commit = git_rev(line.split("=", 1)[1].strip())
        self.built_from = None  # the revision octbuild records in its files' provenance
        self.force = force_flag(self.octbuild)

    def revision(self):
        return self.built_from or self.source_commit

    def describe(self):
        return {"name": self.name, "dir": self.dir, "build_type": self.build_type,
                "source_commit": self.source_commit, "built_from": self.built_from}


def record_provenance(b, octv):
    try:
        out = subprocess.run([b.octbuild, "info", octv, "--json"], capture_output=True,
                             text=True, check=True).stdout
        b.built_from = json.loads(out).get("provenance", {}).get("git_revision")
    except (OSError, subprocess.CalledProcessError, ValueError):
        pass


# ---- Runs ---------------------------------------------------------------------------

_DROP_WARNED = []


def drop_caches():
    """sync, then drop the page cache; False (with one warning) where that is refused."""
    subprocess.run(["sync"], check=False)
    try:
        with open("/proc/sys/vm/drop_caches", "w") as f:
            f.write("3\n")
        return True
    except OSError as e:
        if not _DROP_WARNED:
            log(f"warning: could not drop the page cache ({e}; needs root): runs are recorded "
                "as cache 'warm'")
            _DROP_WARNED.append(1)
        return False


class FreeSampler(threading.Thread):
    """The lowest free space of a filesystem, sampled every 0.1 s until stopped."""

    def __init__(self, path):
        super().__init__(daemon=True)
        self.path, self.stop, self.lowest, self.samples = path, threading.Event(), None, 0

    def run(self):
        while True:
            free = free_bytes(self.path)
            self.lowest = free if self.lowest is None else min(self.lowest, free)
            self.samples += 1
            if self.stop.wait(0.1):
                break


def one_run(b, inp, src, work, run_no, threads, warm, timeout=None):
    out = os.path.join(work, f"out_{b.name}.octv")
    stats = os.path.join(work, f"stats_{b.name}.json")
    timef = os.path.join(work, f"time_{b.name}.txt")
    for p in (out, stats, timef):
        if os.path.exists(p):
            os.remove(p)
    cache = "warm" if warm else ("cold" if drop_caches() else "warm")
    cmd = [b.octbuild, src, "--dims", inp.dims_arg] + inp.build_args + \
        ["-o", out] + b.force + ["-q", "--stats-json", stats]
    if threads:
        cmd += ["--threads", str(threads)]
    env = dict(os.environ, TMPDIR=work)
    free_before = free_bytes(work)
    sampler = FreeSampler(work)
    sampler.start()
    t0 = time.monotonic()
    proc = subprocess.Popen(["/usr/bin/time", "-v", "-o", timef] + cmd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            errors="replace", start_new_session=True)
    stopped = False
    try:
        output, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        # --timeout: the whole process group (time and octbuild), then its temporary.
        os.killpg(proc.pid, signal.SIGKILL)
        output, _ = proc.communicate()
        stopped = True
        for name in os.listdir(work):
            if name.startswith(f".out_{b.name}.octv.tmp"):
                os.remove(os.path.join(work, name))
    p = subprocess.CompletedProcess(proc.args, proc.returncode, output)
    wall = time.monotonic() - t0
    sampler.stop.set()
    sampler.join()
    rec = {"input": inp.spec, "bin": b.name, "run": run_no, "cache": cache, "rc": p.returncode,
           "wall_s": wall, "command": " ".join(cmd)}
    rss_kb = None
    try:
        for line in open(timef):
            if "Maximum resident set size (kbytes)" in line:
                rss_kb = int(line.rsplit(":", 1)[1])
    except (OSError, ValueError):
        pass
    rec["peak_rss_mib"] = rss_kb / 1024 if rss_kb is not None else None
    if stopped:
        rec["error"] = f"stopped after {timeout:g} s (--timeout)"
        rec["stopped_after_s"] = timeout
        log(f"  [{b.name}] run {run_no}: {rec['error']}")
    elif p.returncode != 0 or not os.path.exists(stats):
        lines = [l for l in p.stdout.splitlines() if l.strip() and not l.startswith("\t")
                 and not l.startswith("Command ")]
        rec["error"] = f"exit {p.returncode}: {lines[-1][:200] if lines else '(no output)'}"
        log(f"  [{b.name}] run {run_no}: FAILED ({rec['error']})")
    else:
        with open(stats) as f:
            j = json.load(f)
        secs = j.get("seconds", {})
        total = secs.get("total")
        file_bytes = j.get("file_bytes") or os.path.getsize(out)
        rec.update({
            "total_s": total,
            "mb_s": inp.bytes / total / 1e6 if total else None,
            "file_mib": file_bytes / MIB,
            "threads": j.get("threads"),
            "stats_peak_rss_mib": j.get("peak_rss_mib"),
        })
        for k in PHASES:
            rec[k + "_s"] = secs.get(k)
        rec["write_share"] = secs["write"] / total if total and secs.get("write") is not None else None
        low = sampler.lowest if sampler.lowest is not None else free_before
        rec["disk_used_peak_mib"] = (free_before - low) / MIB
        rec["temporaries_mib"] = max(0.0, (free_before - low - file_bytes) / MIB)
        rec["free_samples"] = sampler.samples
        if b.built_from is None:
            record_provenance(b, out)
        log(f"  [{b.name}] run {run_no} ({cache}): {total:.1f} s, {rec['mb_s']:.0f} MB/s, "
            f"RSS {rec['peak_rss_mib']:.0f} MiB, temporaries {rec['temporaries_mib']:.0f} MiB")
    for p_ in (out, stats, timef):
        if os.path.exists(p_):
            os.remove(p_)
    return rec


# ---- Report -------------------------------------------------------------------------

FIELDS = ["total_s", "wall_s", "mb_s"] + [k + "_s" for k in PHASES] + \
    ["write_share", "peak_rss_mib", "file_mib", "temporaries_mib"]


def medians(runs):
    ok = [r for r in runs if "error" not in r]
    m = {"runs": len(runs), "ok_runs": len(ok),
         "errors": [r["error"] for r in runs if "error" in r]}
    for k in FIELDS:
        vals = [r[k] for r in ok if r.get(k) is not None]
        m[k] = statistics.median(vals) if vals else None
    stopped = [r["stopped_after_s"] for r in runs if "stopped_after_s" in r]
    if stopped and not ok:
        m["stopped_after_s"] = min(stopped)
    return m


def fmt(v, spec):
    return "" if v is None else format(v, spec)


def table(inp, bins, summary, runs_n):
    print(f"\n## {inp.label}: {inp.gib():.3g} GiB ({inp.bytes / 1e6:.0f} MB) of uint8 voxels"
          + (f", median of {runs_n} runs" if runs_n > 1 else ""))
    print("| build | total s | wall s | MB/s | read s | octree s | select s | compress s | write s "
          "| reduce s | write % | peak RSS MiB | file MiB | temporaries MiB |")
    print("| --- |" + " ---: |" * 13)
    for b in bins:
        m = summary[b.name]
        if not m["ok_runs"]:
            print(f"| {b.name} | failed: {m['errors'][0]} |" + " |" * 12)
            continue
        secs = lambda v: fmt(v, ".2f" if v is not None and v < 10 else ".1f")
        cells = [secs(m["total_s"]), secs(m["wall_s"]), fmt(m["mb_s"], ".0f")]
        cells += [fmt(m[k + "_s"], ".2f") for k in PHASES]
        cells += [fmt(None if m["write_share"] is None else 100 * m["write_share"], ".1f"),
                  fmt(m["peak_rss_mib"], ".0f"), fmt(m["file_mib"], ".1f"),
                  fmt(m["temporaries_mib"], ".0f")]
        note = f" ({m['ok_runs']} of {m['runs']} runs ok)" if m["errors"] else ""
        print(f"| {b.name}{note} | " + " | ".join(cells) + " |")


def summary_table(inputs, bins, results):
    print("\n## Summary (MB/s: target >= 400; peak RSS: target < 1024 MiB)")
    print("| input | GiB | " + " | ".join(f"{b.name} MB/s | {b.name} peak RSS MiB" for b in bins) + " |")
    print("| --- | ---: |" + " ---: | ---: |" * len(bins))
    for inp in inputs:
        s = results.get(inp.spec)
        if not s:
            continue
        cells = []
        for b in bins:
            m = s["summary"][b.name]
            cells += [fmt(m["mb_s"], ".0f") or "failed", fmt(m["peak_rss_mib"], ".0f")]
        print(f"| {inp.label} | {inp.gib():.3g} | " + " | ".join(cells) + " |")
    print("\n## Targets")
    for inp in inputs:
        s = results.get(inp.spec)
        if not s:
            continue
        for b in bins:
            m = s["summary"][b.name]
            if not m["ok_runs"]:
                print(f"- {inp.label}, {b.name}: failed ({m['errors'][0]})")
                continue
            judge = lambda ok: "met" if ok else "missed"
            print(f"- {inp.label}, {b.name}: {m['mb_s']:.0f} MB/s ({judge(m['mb_s'] >= TARGET_MB_S)}), "
                  f"peak RSS {m['peak_rss_mib']:.0f} MiB ({judge(m['peak_rss_mib'] < TARGET_RSS_MIB)}), "
                  f"write {100 * m['write_share']:.1f}% of the total "
                  f"({judge(m['write_share'] <= TARGET_WRITE_SHARE)}); temporaries "
                  f"{m['temporaries_mib']:.0f} MiB beyond the {m['file_mib']:.1f} MiB output")


def chart(path, inputs, bins, results, subtitle):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.ticker import FuncFormatter, NullLocator
    except ImportError as e:
        log(f"no chart: matplotlib not importable ({e}); run with /usr/bin/python3")
        return
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    xs_all = [inp.gib() for inp in inputs if inp.spec in results]
    for panel, (ax, key, ylabel, target, tlabel) in enumerate([
            (axes[0], "mb_s", "input MB/s (bytes / octbuild total s)", TARGET_MB_S, "target 400 MB/s"),
            (axes[1], "peak_rss_mib", "peak RSS, MiB", TARGET_RSS_MIB, "target 1024 MiB")]):
        for i, b in enumerate(bins):
            c = colours[i % len(colours)]
            for kind, style in (("vessels", dict(marker="o", linestyle="-")),
                                ("ml", dict(marker="D", linestyle="none", markersize=9,
                                            markerfacecolor="none", markeredgewidth=2))):
                pts = sorted((inp.gib(), results[inp.spec]["summary"][b.name][key])
                             for inp in inputs if inp.kind == kind and inp.spec in results
                             and results[inp.spec]["summary"][b.name][key] is not None)
                if pts:
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], color=c,
                            label=f"{b.name}: " + ("sparse (vessels)" if kind == "vessels"
                                                   else "dense (Marschner-Lobb)"), **style)
            if key == "mb_s":  # runs stopped by --timeout: the rate they stayed below
                bound = [(inp.gib(), inp.bytes / results[inp.spec]["summary"][b.name]
                          ["stopped_after_s"] / 1e6) for inp in inputs if inp.spec in results
                         and results[inp.spec]["summary"][b.name].get("stopped_after_s")]
                if bound:
                    ax.plot([p[0] for p in bound], [p[1] for p in bound], color=c, marker="v",
                            linestyle="none", markersize=9,
                            label=f"{b.name}: stopped at --timeout (below this)")
        ax.axhline(target, color="grey", linestyle="--", linewidth=1.2, label=tlabel)
        if xs_all and max(xs_all) > 2 * min(xs_all):
            ax.set_xscale("log", base=2)
        if xs_all:
            ax.set_xticks(sorted(set(xs_all)))
            ax.xaxis.set_minor_locator(NullLocator())
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
        ax.margins(x=0.08)
        ax.set_xlabel("input size, GiB (uint8)")
        ax.set_ylabel(ylabel)
        ax.set_ylim(bottom=0)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_title("octbuild throughput against input size")
    axes[1].set_title("octbuild peak memory against input size")
    fig.suptitle(subtitle, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    log(f"chart: {path}")


# ---- Main ---------------------------------------------------------------------------

def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] + "\n\n" + __doc__.split("\n\n")[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG)
    ap.add_argument("--bin", action="append", metavar="NAME=DIR",
                    help="a build's bin folder holding octbuild (and, for the first, octsample); "
                         f"repeatable (default: after={os.path.join(root, 'build', 'bin')})")
    ap.add_argument("--inputs", default=DEFAULT_INPUTS, metavar="SPEC,...",
                    help=f"KIND:XxYxZ list, KIND vessels or ml (default: {DEFAULT_INPUTS})")
    ap.add_argument("--runs", type=int, default=1, help="runs per build and input (medians when > 1)")
    ap.add_argument("--work", default=os.path.join(os.path.dirname(root), "scale-work"),
                    help="scratch folder for the inputs, outputs and temporaries "
                         "(default: <repo>/../scale-work)")
    ap.add_argument("--keep-inputs", action="store_true", help="keep each input after its runs")
    ap.add_argument("--warm", action="store_true", help="do not drop the page cache before each run")
    ap.add_argument("--timeout", type=float, default=None, metavar="S",
                    help="stop a run after S seconds; it is reported as stopped, with S as a lower bound")
    ap.add_argument("--threads", type=int, default=0, help="octbuild --threads (default: its own, every core)")
    ap.add_argument("--margin-gib", type=float, default=3.0,
                    help="free space required beyond an input before generating it (default 3)")
    ap.add_argument("--json", default=None, help="write the machine, builds, every run and the medians here")
    ap.add_argument("--chart", default=None, metavar="FILE.png",
                    help="draw MB/s and peak RSS against input size, one line per build")
    a = ap.parse_args()
    if a.runs < 1:
        ap.error("--runs must be at least 1")

    bins = []
    for spec in a.bin or [f"after={os.path.join(root, 'build', 'bin')}"]:
        if "=" not in spec:
            ap.error(f"--bin {spec}: expected NAME=DIR")
        name, folder = spec.split("=", 1)
        if any(b.name == name for b in bins):
            ap.error(f"--bin {name}: that name is given twice")
        bins.append(Bin(name, folder))
    octsample = bins[0].octsample
    if not os.access(octsample, os.X_OK):
        raise SystemExit(f"octbuild_scale_bench: no executable octsample in {bins[0].dir} (the first "
                         "--bin's octsample generates the inputs)")
    inputs = [Input(s.strip()) for s in a.inputs.split(",") if s.strip()]
    work = os.path.abspath(a.work)
    os.makedirs(work, exist_ok=True)

    # Refuse now rather than after hours of runs: the inputs still to generate must fit,
    # one at a time (or all together with --keep-inputs).
    todo = [inp.bytes for inp in inputs if not present(inp, work)]
    if todo:
        need = (sum(todo) if a.keep_inputs else max(todo)) + a.margin_gib * GIB
        check_space(work, need, ("the inputs kept" if a.keep_inputs else "the largest input")
                    + f" to generate + {a.margin_gib:g} GiB for the output and temporaries")

    started = datetime.datetime.now().isoformat(timespec="seconds")
    mach = machine()
    results, all_runs = {}, []
    for inp in inputs:
        src = prepare_input(inp, octsample, work, a.margin_gib)
        runs = {b.name: [] for b in bins}
        for r in range(a.runs):
            order = bins if r % 2 == 0 else list(reversed(bins))
            for b in order:
                log(f"{inp.label}: run {r + 1}/{a.runs}, {b.name}")
                rec = one_run(b, inp, src["path"], work, r + 1, a.threads, a.warm, a.timeout)
                runs[b.name].append(rec)
                all_runs.append(rec)
        results[inp.spec] = {"label": inp.label, "kind": inp.kind, "dims": list(inp.dims),
                             "input_bytes": inp.bytes, "input_gib": inp.gib(), **src,
                             "summary": {b.name: medians(runs[b.name]) for b in bins}}
        if not a.keep_inputs and os.path.exists(src["path"]):
            os.remove(src["path"])
            log(f"deleted {src['path']}")

    caches = sorted({r["cache"] for r in all_runs})
    cache = caches[0] if len(caches) == 1 else "mixed"
    threads = sorted({r.get("threads") for r in all_runs if r.get("threads")})
    print("# octbuild at scale (issue 18)")
    print(f"machine: {mach}; at the end: load average "
          f"{' '.join(open('/proc/loadavg').read().split()[:3])}")
    for b in bins:
        print(f"build {b.name}: {b.dir}; revision {b.revision()}"
              + (" (recorded by its octbuild)" if b.built_from else "")
              + f"; build type {b.build_type}")
    print(f"threads: {a.threads or 'octbuild default (every core)'}"
          + (f" (octbuild reports {', '.join(map(str, threads))})" if threads else "")
          + f"; cache: {cache}" + ("" if a.warm else " (sync + drop_caches before each run)")
          + f"; runs: {a.runs}, builds interleaved; work: {work}")
    for inp in inputs:
        if inp.spec in results:
            table(inp, bins, results[inp.spec]["summary"], a.runs)
    summary_table(inputs, bins, results)
    temps = [r["temporaries_mib"] for r in all_runs if r.get("temporaries_mib") is not None]
    if temps:
        print(f"\nLargest temporaries of any run: {max(temps):.0f} MiB beyond its output "
              "(free space of --work sampled every 0.1 s; other writers on that filesystem count too)")

    if a.json:
        with open(a.json, "w") as f:
            json.dump({"machine": mach, "started": started,
                       "finished": datetime.datetime.now().isoformat(timespec="seconds"),
                       "bench_commit": git_rev(root), "builds": [b.describe() for b in bins],
                       "args": vars(a), "cache": cache, "targets": {
                           "mb_s": TARGET_MB_S, "peak_rss_mib": TARGET_RSS_MIB,
                           "write_share": TARGET_WRITE_SHARE},
                       "inputs": results, "runs": all_runs}, f, indent=2)
        log(f"json: {a.json}")
    if a.chart:
        chart(a.chart, inputs, bins, results,
              f"{mach.split(';')[0]}; cache {cache}; {a.runs} run(s) per build, median; "
              + ", ".join(f"{b.name} = {b.revision()}" for b in bins))
    return 0


if __name__ == "__main__":
    sys.exit(main())

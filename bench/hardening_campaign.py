#!/usr/bin/env python3
"""The second hardening campaign's cases (issue 17), run against one or more builds.

Each case runs a tool as a hostile user would and judges the outcome: "ok" when the
tool did what a real tool must (refused with a clear message, kept the user's files,
stayed within bounds), "defect" otherwise. Run it against the build before the
campaign and the current one to get the before/after table of the closing note:

    bench/hardening_campaign.py --bin before=/tmp/base17/bin --bin after=build/bin

Not a test: ctest holds the tests (tests/hardening/); this script is how the table
was counted, over the same classes, with cases the tests do not repeat (peak memory
and time of runaway frames). It needs root only for the device-file case (mknod).
"""
import argparse
import gzip
import json
import os
import random
import shutil
import signal
import stat
import struct
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


# ---- Inputs ---------------------------------------------------------------------

def nifti(path, dims, data, datatype=2, bitpix=8, pixdim=(1, 1, 1), vox_offset=352.0,
          magic=b"n+1\0", compress=False):
    """A NIfTI-1 single file (or header only when magic is ni1 and data is None)."""
    h = bytearray(348)
    struct.pack_into("<i", h, 0, 348)
    struct.pack_into("<8h", h, 40, 3, dims[0], dims[1], dims[2], 1, 1, 1, 1)
    struct.pack_into("<hh", h, 70, datatype, bitpix)
    struct.pack_into("<8f", h, 76, 1.0, *[float(p) for p in pixdim], 1, 1, 1, 1)
    struct.pack_into("<f", h, 108, vox_offset)
    struct.pack_into("<f", h, 112, 1.0)
    h[344:348] = magic
    body = bytes(h) + (b"\0" * 4 if magic == b"n+1\0" else b"") + (data or b"")
    if compress:
        body = gzip.compress(body)
    with open(path, "wb") as f:
        f.write(body)


def make_inputs(work, tools):
    os.makedirs(work, exist_ok=True)
    sample = os.path.join(tools, "octsample")
    subprocess.run([sample, "knot", "-q", "-o", f"{work}/knot.raw"], check=True,
                   stdin=subprocess.DEVNULL)
    subprocess.run([sample, "vessels", "-q", "-o", f"{work}/ves.raw"], check=True)
    subprocess.run([sample, "demo", "--dims", "4096,4096,2", "-q", "-o", f"{work}/flat.raw"],
                   check=True)
    rnd = random.Random(5)
    small = bytes(rnd.randrange(256) for _ in range(20 * 18 * 16))
    open(f"{work}/small.raw", "wb").write(small)
    d = (20, 18, 16)
    nifti(f"{work}/px2.nii", d, small, pixdim=(2, 2, 2))
    for name, p in [("px0", 0.0), ("pxnan", float("nan")), ("pxinf", float("inf")),
                    ("pxtiny", 1e-30)]:
        nifti(f"{work}/{name}.nii", d, small, pixdim=(p, 1, 1))
    nifti(f"{work}/gz_named.nii", d, small, compress=True)
    nifti(f"{work}/pair.hdr", d, None, magic=b"ni1\0", vox_offset=0.0)
    open(f"{work}/pair.img", "wb").write(small)
    nifti(f"{work}/voxoff.nii", d, small, vox_offset=1e20)
    floats = [0.5] * (20 * 18 * 16)
    floats[7] = float("inf")
    nifti(f"{work}/inf.nii", d, struct.pack(f"<{len(floats)}f", *floats), datatype=16,
          bitpix=32)
    # A .nii.gz cut short that claims 4096^3 voxels.
    nifti(f"{work}/cut.nii", (4096, 4096, 4096), small)
    open(f"{work}/cut.nii.gz", "wb").write(gzip.compress(open(f"{work}/cut.nii", "rb").read())[:200])
    os.remove(f"{work}/cut.nii")
    tf = "octvol-tf 1\ninterpolation linear\n"
    open(f"{work}/bom.tf", "w", encoding="utf-8-sig").write(
        tf + "0 0 0 0 0\n80 1 1 1 0\n120 1 0.9 0.8 1\n255 1 0.9 0.8 1\n")
    open(f"{work}/huge.tf", "w").write(tf + "-1e308 0 0 0 0\n0 1 1 1 0\n1e308 1 1 1 1\n")
    os.makedirs(f"{work}/tfdir", exist_ok=True)


def nan_pfm(path):
    """An all-NaN float image, as a PFM (OpenImageIO reads it)."""
    w = h = 8
    with open(path, "wb") as f:
        f.write(b"PF\n8 8\n-1.0\n")
        f.write(struct.pack(f"<{w * h * 3}f", *([float("nan")] * (w * h * 3))))


# ---- Running ----------------------------------------------------------------------

class Run:
    def __init__(self, cmd, cwd, timeout=60, limit_as=None, fsize_kib=None, signal_after=None,
                 when_started=None):
        pre = ""
        if fsize_kib is not None:
            pre += f"ulimit -f {fsize_kib}; "
        if limit_as is not None:
            pre += f"ulimit -v {limit_as // 1024}; "
        full = f"{pre}exec /usr/bin/time -f '@@rss %M' {cmd}"
        t0 = time.time()
        p = subprocess.Popen(["bash", "-c", full], cwd=cwd, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, errors="replace",
                             start_new_session=True)
        if when_started:  # (path, action): once the tool has written path, act
            path, action = when_started
            while not os.path.exists(path) and p.poll() is None and time.time() - t0 < 30:
                time.sleep(0.005)
            action()
        if signal_after:
            sig, after = signal_after
            time.sleep(after)
            for child in subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True,
                                        text=True).stdout.split():
                os.kill(int(child), sig)
        try:
            out, _ = p.communicate(timeout=timeout)
            self.timed_out = False
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            out, _ = p.communicate()
            self.timed_out = True
        self.seconds = time.time() - t0
        self.rss_mb = 0.0
        lines = []
        for line in out.splitlines():
            if line.startswith("@@rss "):
                self.rss_mb = int(line.split()[1]) / 1024
            elif line.startswith("Command terminated by signal") or line.startswith(
                    "Command exited with non-zero status"):
                continue
            else:
                lines.append(line)
        self.out = "\n".join(lines)
        rc = p.returncode
        # /usr/bin/time reports a child killed by a signal as exit 128+sig itself.
        self.rc = rc if rc >= 0 else 128 - rc

    def summary(self):
        first = self.out.strip().splitlines()[-1][:150] if self.out.strip() else ""
        return f"exit {self.rc}" + (" (timeout)" if self.timed_out else "") + (
            f", {self.rss_mb:.0f} MB, {self.seconds:.1f} s" if self.rss_mb > 150 else "") + (
            f": {first}" if first else "")


def png_alpha_max(path):
    try:
        from PIL import Image
        im = Image.open(path).convert("RGBA")
        return max(im.getchannel("A").getdata())
    except Exception:
        return -1


# ---- Cases ------------------------------------------------------------------------

def cases(B, W, octv):
    """(class, name, function(ctx) -> (ok, run)). `octv` is the volume built by B."""
    ob, orr, os_ = f"{B}/octbuild", f"{B}/octrender", f"{B}/octsample"
    small = f"{W}/small.raw --dims 20,18,16"
    has_force = "--force" in subprocess.run([orr, "render", "--help"], capture_output=True,
                                            text=True).stdout
    F = " --force" if has_force else ""  # octrender render before the campaign had none
    help_text = subprocess.run([orr, "render", "--help"], capture_output=True, text=True).stdout
    LOD0 = " --lod 0" if "--lod" in help_text else ""  # full resolution, where levels exist
    out = []

    def case(cls, name):
        def wrap(fn):
            out.append((cls, name, fn))
            return fn
        return wrap

    def fresh(name):
        p = os.path.join(W, "out", name)
        if os.path.lexists(p):
            if os.path.isdir(p) and not os.path.islink(p):
                shutil.rmtree(p)
            else:
                os.remove(p)
        return p

    def expect(cmd, code, text=None, **kw):
        """Runs `cmd`: ok when it exits `code` and (if given) says `text`."""
        r = Run(cmd, W, **kw)
        return r.rc == code and (text is None or text in r.out), r

    def survives(path, run):
        """Runs `run` (which should refuse to touch `path`); whether `path` kept its
        bytes, which are put back if not, so later cases find the input whole."""
        data = open(path, "rb").read()
        r = run()
        kept = open(path, "rb").read() == data
        if not kept:
            open(path, "wb").write(data)
        return r.rc != 0 and kept, r

    cls = "Files the tools must never destroy"

    @case(cls, "octbuild -o DEVICE --force")
    def _():
        dev = fresh("null")
        os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        r = Run(f"{ob} {small} -q -o {dev} --force", W)
        return r.rc != 0 and stat.S_ISCHR(os.lstat(dev).st_mode), r

    @case(cls, "export -o DEVICE --force")
    def _():
        dev = fresh("null2")
        os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        r = Run(f"{ob} export {octv} -q -o {dev} --force", W)
        return r.rc != 0 and stat.S_ISCHR(os.lstat(dev).st_mode), r

    @case(cls, "octbuild -o FIFO --force")
    def _():
        fifo = fresh("fifo")
        os.mkfifo(fifo)
        r = Run(f"{ob} {small} -q -o {fifo} --force", W, timeout=20)
        return r.rc != 0 and not r.timed_out and stat.S_ISFIFO(os.lstat(fifo).st_mode), r

    @case(cls, "octbuild -o SYMLINK --force (written through)")
    def _():
        target, link = fresh("real.octv"), fresh("link.octv")
        open(target, "wb").write(b"old")
        os.symlink(target, link)
        r = Run(f"{ob} {small} -q -o {link} --force", W)
        return (r.rc == 0 and os.path.islink(link) and os.path.getsize(target) > 3), r

    @case(cls, "octbuild -o DANGLING-SYMLINK --force")
    def _():
        link = fresh("dangling.octv")
        os.symlink(os.path.join(W, "out", "nowhere", "x.octv"), link)
        r = Run(f"{ob} {small} -q -o {link} --force", W)
        return r.rc != 0 and os.path.islink(link), r

    @case(cls, "replacing a 0600 file keeps 0600")
    def _():
        p = fresh("private.octv")
        open(p, "wb").write(b"old")
        os.chmod(p, 0o600)
        r = Run(f"{ob} {small} -q -o {p} --force", W)
        return r.rc == 0 and stat.S_IMODE(os.stat(p).st_mode) == 0o600, r

    @case(cls, "render --stats-json INPUT.octv")
    def _():
        return survives(octv, lambda: Run(f"{orr} render {octv} --size 16x16 -q -o "
                                          f"{fresh('a.png')} --stats-json {octv}", W))

    @case(cls, "render --stats-json EXISTING without --force")
    def _():
        p = fresh("keep.json")
        open(p, "w").write("mine")
        r = Run(f"{orr} render {octv} --size 16x16 -q -o {fresh('b.png')} --stats-json {p}", W)
        return r.rc != 0 and open(p).read() == "mine", r

    @case(cls, "render -o X.png --stats-json X.png")
    def _():
        p = fresh("same.png")
        r = Run(f"{orr} render {octv} --size 16x16 -q -o {p} --stats-json {p}", W)
        return r.rc != 0 and not os.path.exists(p), r

    @case(cls, "octbuild --stats-json INPUT")
    def _():
        return survives(f"{W}/small.raw", lambda: Run(
            f"{ob} {small} -q -o {fresh('c.octv')} --stats-json {W}/small.raw", W))

    @case(cls, "octbuild -o INPUT --force")
    def _():
        return survives(f"{W}/small.raw",
                        lambda: Run(f"{ob} {small} -q -o {W}/small.raw --force", W))

    @case(cls, "export -o INPUT.octv --force")
    def _():
        return survives(octv, lambda: Run(f"{ob} export {octv} -q -o {octv} --force", W))

    @case(cls, "render -o EXISTING.png without --force")
    def _():
        p = fresh("old.png")
        open(p, "wb").write(b"old")
        r = Run(f"{orr} render {octv} --size 16x16 -q -o {p}", W)
        return r.rc != 0 and open(p, "rb").read() == b"old", r

    @case(cls, "octsample -o EXISTING without --force")
    def _():
        p = fresh("old.raw")
        open(p, "wb").write(b"old")
        r = Run(f"{os_} demo --dims 8,8,8 -q -o {p}", W)
        return r.rc != 0 and open(p, "rb").read() == b"old", r

    for tool, cmd in [("render", f"{orr} render {octv} --size 16x16 -q -o -"),
                      ("octbuild", f"{ob} {small} -q -o -"),
                      ("export", f"{ob} export {octv} -q -o -"),
                      ("octsample", f"{os_} demo --dims 8,8,8 -q -o -")]:
        @case(cls, f"{tool} -o -")
        def _(cmd=cmd):
            dash = os.path.join(W, "out", "-")
            if os.path.exists(dash):
                os.remove(dash)
            r = Run(cmd, os.path.join(W, "out"))
            return r.rc != 0 and not os.path.exists(dash), r

    cls = "Crashes and kills"
    for kib in (200, 600, 1000):
        @case(cls, f"octbuild knot, file-size limit {kib} KiB (full disk)")
        def _(kib=kib):
            d = os.path.join(W, "out", f"fs{kib}")
            shutil.rmtree(d, ignore_errors=True)
            os.makedirs(d)
            r = Run(f"{ob} {W}/knot.raw --dims 256,256,256 -q -o {d}/k.octv", W, fsize_kib=kib)
            return r.rc == 4 and not os.listdir(d), r

    @case(cls, "render 256x256, file-size limit 8 KiB")
    def _():
        d = os.path.join(W, "out", "fsr")
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        r = Run(f"{orr} render {octv} --size 256x256 -q -o {d}/r.png --frames 3", W, fsize_kib=8)
        return r.rc == 4 and not os.listdir(d), r

    @case(cls, "octsample knot, file-size limit 100 KiB")
    def _():
        d = os.path.join(W, "out", "fss")
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        r = Run(f"{os_} knot -q -o {d}/k.raw", W, fsize_kib=100)
        return r.rc == 4 and not os.listdir(d) and "bad_alloc" not in r.out, r

    for sig in (signal.SIGUSR1, signal.SIGALRM, signal.SIGXCPU, signal.SIGTERM):
        @case(cls, f"{sig.name} during a build")
        def _(sig=sig):
            d = os.path.join(W, "out", f"sig{sig.name}")
            shutil.rmtree(d, ignore_errors=True)
            os.makedirs(d)
            # zstd level 19 makes the build last seconds: the signal lands mid-build.
            r = Run(f"{ob} {W}/ves.raw --dims 419,419,1218 --level 19 -q -o {d}/v.octv", W,
                    signal_after=(sig, 0.8))
            return (r.rc == 128 + sig and not os.listdir(d) and "stopped by" in r.out), r

    @case(cls, "a .octv truncated while it renders")
    def _():
        victim = os.path.join(W, "out", "victim.octv")
        shutil.copy(f"{W}/vessels.octv", victim)
        d = os.path.join(W, "out", "trunc")
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        size = os.path.getsize(victim)
        r = Run(f"{orr} render {victim} --size 64x64 -q --frames 300 --memory 1{LOD0} -o {d}/t.png",
                W,
                timeout=120, when_started=(f"{d}/t_0000.png",
                                           lambda: os.truncate(victim, size // 3)))
        return r.rc == 3, r

    # Full resolution (--lod 0) where the build has levels of detail: the same data
    # as a build without them draws.
    cls = "Runaway resources"
    for args in ("--zoom 100", "--zoom 200", "--step 1e5"):
        @case(cls, f"rc knot 512x512 {args}")
        def _(args=args):
            r = Run(f"{orr} render {W}/knot.octv --size 512x512 -q -o "
                    f"{fresh('z.png')} {args}{F}{LOD0}", W, timeout=90, limit_as=6 << 30)
            return r.rc == 0 and r.rss_mb < 500 and r.seconds < 5, r

    for method in ("reference", "tm", "rc"):
        @case(cls, f"{method}: 4096x4096x2 volume (32 MB), 512x512")
        def _(method=method):
            r = Run(f"{orr} render {W}/flat.octv --size 512x512 -q --method {method} "
                    f"-o {fresh('f.png')}{LOD0}", W, timeout=90, limit_as=8 << 30)
            return r.rc == 0 and r.rss_mb < 600, r

    @case(cls, "out of memory is worded as such")
    def _():
        r = Run(f"{orr} render {W}/knot.octv --size 4096x4096 -q --method reference "
                f"-o {fresh('m.png')}", W, limit_as=700 << 20)
        return r.rc == 4 and "out of memory:" in r.out, r

    cls = "Silently wrong results"

    @case(cls, "--spacing 1,1,1 for a NIfTI saying 2,2,2")
    def _():
        p = fresh("sp.octv")
        Run(f"{ob} {W}/px2.nii --spacing 1,1,1 -q -o {p}", W)
        r = Run(f"{orr} info --json {p}", W)
        try:
            sp = json.loads(r.out)["spacing"]
        except Exception:
            sp = None
        return sp == [1, 1, 1] or sp == [1.0, 1.0, 1.0], r

    for flag in ("--dims 20,18,16", "--type uint16", "--header 10", "--endian big"):
        @case(cls, f"{flag} with a NIfTI input")
        def _(flag=flag):
            r = Run(f"{ob} {W}/px2.nii {flag} -q -o {fresh('ig.octv')}", W)
            return r.rc == 1, r

    def nonblank(extra, name):
        p = fresh(name)
        r = Run(f"{orr} render {W}/knot.octv --size 64x64 -q -o {p} {extra}", W)
        return (r.rc != 0 and "error" in r.out) or (r.rc == 0 and png_alpha_max(p) > 0), r

    for extra in ("--zoom 1e12", f"--tf {W}/huge.tf", "--up 1e300,1e300,1e300",
                  "--direction 1e-200,0,0"):
        @case(cls, f"rc {extra}: not a silent blank image")
        def _(extra=extra):
            return nonblank(extra, "blank.png")

    @case(cls, "compare all-NaN with itself")
    def _():
        nan_pfm(f"{W}/nan.pfm")
        r = Run(f"{orr} compare {W}/nan.pfm {W}/nan.pfm", W)
        return r.rc != 0 or ("identical" not in r.out.replace("never identical", "")
                             and "NaN" in r.out), r

    @case(cls, "compare RGBA with RGB says how channels matched")
    def _():
        rgba = fresh("ca.png")
        Run(f"{orr} render {W}/knot.octv --size 16x16 -q -o {rgba}", W)
        from PIL import Image
        Image.open(rgba).convert("RGB").save(fresh("cb.png"))
        return expect(f"{orr} compare {rgba} {W}/out/cb.png", 0, "alpha read as 1")

    @case(cls, "forced --selection missing part of the support: said without --stats")
    def _():
        p = fresh("selnote.octv")
        Run(f"{ob} {W}/knot.raw --dims 256,256,256 --range hi=200:255 -q -o {p}", W)
        r = Run(f"{orr} render {p} --size 32x32 --preset ramp --selection hi -o {fresh('s.png')}",
                W)
        return r.rc == 0 and "does not cover" in r.out, r

    @case(cls, "Inf voxels")
    def _():
        return expect(f"{ob} {W}/inf.nii -q -o {fresh('inf.octv')}", 2, "Inf")

    cls = "Messages"
    for name, what in [("px0", "pixdim 0"), ("pxnan", "pixdim NaN"), ("pxinf", "pixdim Inf"),
                       ("pxtiny", "pixdim 1e-30")]:
        @case(cls, f"{what}: blamed on the header at build time")
        def _(name=name):
            r = Run(f"{ob} {W}/{name}.nii -q -o {fresh(name + '.octv')}", W)
            return r.rc == 2 and "pixdim" in r.out, r

    @case(cls, "gzip file named .nii")
    def _():
        return expect(f"{ob} {W}/gz_named.nii -q -o {fresh('gz.octv')}", 0)

    @case(cls, "Analyze/NIfTI pair .hdr/.img")
    def _():
        return expect(f"{ob} {W}/pair.hdr -q -o {fresh('pair.octv')}", 0)

    @case(cls, "--subvolume 0,0,0:1e10,1e10,1e10")
    def _():
        r = Run(f"{orr} render {octv} --size 16x16 -q -o {fresh('sv.png')} "
                f"--subvolume 0,0,0:1e10,1e10,1e10", W)
        return r.rc == 0 or "does not meet" not in r.out, r

    @case(cls, "vox_offset 1e20")
    def _():
        return expect(f"{ob} {W}/voxoff.nii -q -o {fresh('vo.octv')}", 2, "past the end")

    @case(cls, "transfer function with a UTF-8 BOM")
    def _():
        return expect(f"{orr} render {octv} --size 16x16 -q -o {fresh('bom.png')} "
                      f"--tf {W}/bom.tf", 0)

    @case(cls, "--tf FOLDER")
    def _():
        r = Run(f"{orr} render {octv} --size 16x16 -q -o {fresh('tfd.png')} --tf {W}/tfdir", W)
        return r.rc != 0 and "folder" in r.out, r

    @case(cls, "truncated .nii.gz claiming 4096^3")
    def _():
        r = Run(f"{ob} {W}/cut.nii.gz -q -o {fresh('cut.octv')}", W, limit_as=4 << 30)
        return r.rc == 2 and "truncated" in r.out and r.rss_mb < 1000, r

    @case(cls, "a 250-byte output name (legal; its temporary's name is longer)")
    def _():
        r = Run(f"{ob} {small} -q -o {fresh('n' * 245 + '.octv')}", W)
        return r.rc == 0 and "H5" not in r.out, r

    @case(cls, "CLI11's own errors: the tool's prefix")
    def _():
        return expect(f"{orr} render {octv} --bogus", 1, "octrender: error:")

    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="Example:\n  bench/hardening_campaign.py --bin "
                                        "before=/tmp/base17/bin --bin after=build/bin")
    ap.add_argument("--bin", action="append", required=True, metavar="NAME=DIR",
                    help="a build's bin folder (octbuild, octrender, octsample); repeatable")
    ap.add_argument("--work", default=None, help="scratch folder (default: a temporary one)")
    ap.add_argument("--json", default=None, help="write every case's outcome here")
    a = ap.parse_args()
    builds = [b.split("=", 1) for b in a.bin]
    work = a.work or tempfile.mkdtemp(prefix="octvol-hardening-")
    newest = os.path.abspath(builds[-1][1])
    make_inputs(work, newest)
    results = {}
    for name, bin_dir in builds:
        B = os.path.abspath(bin_dir)
        W = os.path.join(work, name)
        os.makedirs(os.path.join(W, "out"), exist_ok=True)
        for f in os.listdir(work):
            if os.path.isfile(os.path.join(work, f)):
                shutil.copy(os.path.join(work, f), W)
        shutil.copytree(os.path.join(work, "tfdir"), os.path.join(W, "tfdir"), dirs_exist_ok=True)
        octv = f"{W}/small.octv"
        for cmd in [f"{B}/octbuild {W}/small.raw --dims 20,18,16 -q -o {octv} --force",
                    f"{B}/octbuild {W}/knot.raw --dims 256,256,256 -q -o {W}/knot.octv --force",
                    f"{B}/octbuild {W}/flat.raw --dims 4096,4096,2 -q -o {W}/flat.octv --force",
                    f"{B}/octbuild {W}/ves.raw --dims 419,419,1218 -q -o {W}/vessels.octv "
                    "--force"]:
            subprocess.run(cmd.split(), check=True)
        results[name] = []
        for cls, case_name, fn in cases(B, W, octv):
            try:
                ok, r = fn()
                summary = r.summary()
            except Exception as e:  # the case itself failed to run: a defect to look at
                ok, summary = False, f"case error: {e}"
            results[name].append({"class": cls, "case": case_name, "ok": bool(ok),
                                  "outcome": summary})
            print(f"[{name}] {'ok    ' if ok else 'DEFECT'} {cls}: {case_name}: {summary}",
                  flush=True)
    # The table: per class, cases and defects per build.
    print()
    names = [n for n, _ in builds]
    print("| class | cases | " + " | ".join(f"defects {n}" for n in names) + " |")
    print("|---|---:|" + "---:|" * len(names))
    classes = []
    for r in results[names[0]]:
        if r["class"] not in classes:
            classes.append(r["class"])
    for c in classes:
        n = sum(1 for r in results[names[0]] if r["class"] == c)
        print(f"| {c} | {n} | " + " | ".join(
            str(sum(1 for r in results[b] if r["class"] == c and not r["ok"])) for b in names)
            + " |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=1)
    if not a.work:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

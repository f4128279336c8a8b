#!/usr/bin/env python3
"""octrender benchmark: raycasting with templates (rc), without (rc-brute), and the
whole-volume reference; and VolPack (shear-warp) as a peer.

Part 1, per dataset and image size: an orbit of N frames (default 12 over 360
degrees at elevation 20) rendered by each method; reports per method the median
over frames of the frame's wall time, template time, projection and sampling CPU
time (summed over threads), samples, the setup (extraction) time and peak RSS; and
per case the template speedup on the projection phase (rc-brute projection / rc
projection), in total (rc-brute wall / rc wall), and rc against the reference
(reference wall / rc wall), with how far rc's first image is from the reference's.
Cases: ch2 (mricron-data) with presets surface and translucent, the synthetic knot
(256^3) and vessels (419x419x1218) with preset surface.

Part 2, the VolPack peer: bench/volpack/vp_render.c is compiled here (gcc -O2
-lvolpack -lm, into the work folder) and renders brainsmall (libvolpack1-dev) and
ch2 at 256x256 with a ramp opacity over the file's value range, the same view and
lighting as octrender rc --preset ramp; reports both medians, their ratio, and the
paths of both images and a side-by-side comparison.

Usage: bench/rc_bench.py [--build build] [--work DIR] [--frames 12] [--sizes 300,512]
       [--datasets ch2-surface,ch2-translucent,knot,vessels] [--threads 2]
       [--skip-reference] [--skip-volpack] [--volpack-runs 10]

Targets (printed next to the figures, not asserted): ch2 surface at 512x512 <= 25 ms
per frame; rc >= 5x faster than the reference on the vessels; the projection phase
>= 3x faster with templates than without. Not a test: it reports, it asserts nothing.
"""
from benchlib import build_type, force_flag, full_resolution, git_rev, machine, run
import argparse
import csv
import json
import math
import os
import shutil
import statistics
import struct
import sys
import tempfile
import time
import zlib

CH2 = "/usr/share/mricron/templates/ch2.nii.gz"
BRAINSMALL = "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den"
BRAINSMALL_DIMS, BRAINSMALL_HEADER = (128, 128, 84), 62
METHODS = ("rc", "rc-brute", "reference")
# case name -> (dataset, preset)
CASES = {
    "ch2-surface": ("ch2", "surface"),
    "ch2-translucent": ("ch2", "translucent"),
    "knot": ("knot", "surface"),
    "vessels": ("vessels", "surface"),
}
# The presets' alpha support starts at this fraction of the value range
# (lib/shade/transfer_function.cpp); the synthetic volumes store a selection for it.
SUPPORT_FROM = {"surface": 0.30, "translucent": 0.15}


# --- PNG and PGM without third-party modules ----------------------------------------

def png_write(path, width, height, channels, pixels):
    """8-bit grey (1) or RGB (3) PNG from a bytes-like of height rows."""
    colour_type = {1: 0, 3: 2}[channels]
    stride = width * channels
    raw = b"".join(b"\x00" + bytes(pixels[y * stride:(y + 1) * stride]) for y in range(height))

    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data +
                struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, colour_type, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 6)))
        f.write(chunk(b"IEND", b""))


def png_read(path):
    """(width, height, channels, bytearray) of an 8-bit, non-interlaced PNG."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG")
    pos, idat, width = 8, [], None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            width, height, depth, colour_type, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or interlace != 0:
                raise ValueError(f"{path}: only 8-bit non-interlaced PNGs are read here")
            channels = {0: 1, 2: 3, 4: 2, 6: 4}[colour_type]
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    raw = zlib.decompress(b"".join(idat))
    stride, bpp = width * channels, channels
    out = bytearray(stride * height)
    prev = bytearray(stride)
    for y in range(height):
        ftype = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        if ftype == 1:
            for i in range(bpp, stride):
                line[i] = (line[i] + line[i - bpp]) & 255
        elif ftype == 2:
            line = bytearray((a + b) & 255 for a, b in zip(line, prev))
        elif ftype == 3:
            for i in range(stride):
                left = line[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 255
        elif ftype == 4:
            for i in range(stride):
                a = line[i - bpp] if i >= bpp else 0
                b = prev[i]
                c = prev[i - bpp] if i >= bpp else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if (pa <= pb and pa <= pc) else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        out[y * stride:(y + 1) * stride] = line
        prev = line
    return width, height, channels, out


def pgm_read(path):
    with open(path, "rb") as f:
        data = f.read()
    fields, pos = [], 0
    while len(fields) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    if fields[0] != b"P5" or int(fields[3]) != 255:
        raise ValueError(f"{path}: not an 8-bit binary PGM")
    width, height = int(fields[1]), int(fields[2])
    return width, height, bytearray(data[pos + 1:pos + 1 + width * height])


def grey_over_black(width, height, channels, px):
    """Luminance (Rec. 601) of an image composited over black: what VolPack writes."""
    n = width * height
    if channels == 1:
        return bytearray(px)
    out = bytearray(n)
    for i in range(n):
        p = px[i * channels:(i + 1) * channels]
        alpha = p[3] / 255.0 if channels == 4 else (p[1] / 255.0 if channels == 2 else 1.0)
        if channels >= 3:
            y = 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2]
        else:
            y = p[0]
        out[i] = min(255, int(y * alpha + 0.5))
    return out


def image_difference(a, b):
    """Mean and max absolute difference, RMSE, share of pixels off by more than 16."""
    n = len(a)
    diffs = [abs(x - y) for x, y in zip(a, b)]
    return {"mae": sum(diffs) / n, "rmse": math.sqrt(sum(d * d for d in diffs) / n),
            "max": max(diffs), "over16": sum(1 for d in diffs if d > 16) / n}


# --- Part 1: rc, rc-brute, reference ---------------------------------------------------

def info(octrender, path):
    out = run([octrender, "info", path, "--json"], capture_output=True, text=True).stdout
    return json.loads(out)


def prepare(dataset, bindir, work, log):
    """Builds DATASET's .octv in WORK (replacing any) and returns its path."""
    octbuild, octsample = os.path.join(bindir, "octbuild"), os.path.join(bindir, "octsample")
    octrender = os.path.join(bindir, "octrender")
    out = os.path.join(work, f"{dataset}.octv")
    t = time.time()
    if dataset == "ch2":
        if not os.path.exists(CH2):
            return None
        # A selection per preset's support (the paper stores one per intensity range;
        # octrender picks the tightest that covers the transfer function), plus a
        # broad one.
        run([octbuild, CH2, "-o", out, "--range", "brain=30:255", "--force", "-q"])
        lo, hi = info(octrender, out)["value_range"]
        ranges = []
        for preset in ("surface", "translucent"):
            start = math.floor(lo + SUPPORT_FROM[preset] * (hi - lo))
            ranges += ["--range", f"{preset}={start}:{hi:g}"]
        run([octbuild, CH2, "-o", out, "--range", "brain=30:255"] + ranges + ["--force", "-q"])
        log(f"(ch2 selections: {' '.join(ranges[1::2])})")
    else:
        raw = os.path.join(work, f"{dataset}.raw")
        text = run([octsample, dataset, "-o", raw] + force_flag(octsample), capture_output=True,
                   text=True).stdout
        dims = {"knot": "256,256,256", "vessels": "419,419,1218"}[dataset]
        # One selection for the surface preset's support, as the paper stores a
        # selection per intensity range: [lo + 0.30 (hi - lo), hi] of the value range.
        run([octbuild, raw, "--dims", dims, "-o", out, "--force", "-q"])
        lo, hi = info(octrender, out)["value_range"]
        start = math.floor(lo + SUPPORT_FROM["surface"] * (hi - lo))
        run([octbuild, raw, "--dims", dims, "-o", out, "--range", f"surface={start}:{hi:g}",
             "--force", "-q"])
        os.remove(raw)
        log(f"({text.strip()}; selection surface={start}:{hi:g})")
    log(f"(built {out} in {time.time() - t:.1f} s)")
    return out


def render_run(octrender, octv, preset, size, method, args, work, tag, extra=()):
    img_dir = os.path.join(work, "images")
    os.makedirs(img_dir, exist_ok=True)
    out = os.path.join(img_dir, f"{tag}_{size}_{method}.png")
    stats = os.path.join(work, f"stats_{tag}_{size}_{method}.json")
    cmd = [octrender, "render", octv, "-o", out, "--method", method, "--preset", preset,
           "--size", f"{size}x{size}", "--azimuth", str(args.azimuth),
           "--elevation", str(args.elevation), "--frames", str(args.frames),
           "--orbit", str(args.orbit), "--threads", str(args.threads),
           "--stats-json", stats, "-q"] + full_resolution(octrender) + list(extra) + \
        force_flag(octrender, "render")
    t = time.time()
    run(cmd)
    elapsed = time.time() - t
    with open(stats) as f:
        j = json.load(f)
    frames = j["frames"]

    def med(key):
        return statistics.median(fr[key] for fr in frames)

    first = out if args.frames == 1 else out[:-4] + "_0000.png"
    return {"method": method, "wall_ms": med("wall_ms"), "template_ms": med("template_ms"),
            "projection_cpu_ms": med("projection_cpu_ms"), "sampling_cpu_ms": med("sampling_cpu_ms"),
            "samples": med("samples"), "blocks": j.get("blocks", 0),
            "setup_ms": j.get("open_ms", 0) + j.get("extract_ms", 0),
            "peak_rss_mib": j["peak_rss_mib"], "selection": j.get("selection", ""),
            "run_s": elapsed, "image": first, "command": " ".join(cmd)}


def ratio(a, b):
    return a / b if b > 0 else float("nan")


def fmt(x, digits=1):
    if isinstance(x, float) and math.isnan(x):
        return "n/a"
    return f"{x:.{digits}f}"


def part1(args, bindir, work, log):
    octrender = os.path.join(bindir, "octrender")
    cases = [c.strip() for c in args.datasets.split(",") if c.strip()]
    for c in cases:
        if c not in CASES:
            sys.exit(f"rc_bench: unknown dataset '{c}' (expected some of {', '.join(CASES)})")
    sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    built = {}
    rows, groups = [], []
    for case in cases:
        dataset, preset = CASES[case]
        if dataset not in built:
            built[dataset] = prepare(dataset, bindir, work, log)
        octv = built[dataset]
        if octv is None:
            log(f"(skipping {case}: {CH2} is missing)")
            continue
        for size in sizes:
            results = {}
            for method in METHODS:
                if method == "reference" and args.skip_reference:
                    continue
                r = render_run(octrender, octv, preset, size, method, args, work, case)
                log(f"({case} {size}x{size} {method}: {r['wall_ms']:.1f} ms/frame median, "
                    f"run {r['run_s']:.1f} s)")
                results[method] = r
            rc, brute, ref = results.get("rc"), results.get("rc-brute"), results.get("reference")
            g = {"case": case, "size": size, "preset": preset,
                 "projection_speedup": ratio(brute["projection_cpu_ms"], rc["projection_cpu_ms"]),
                 "total_speedup": ratio(brute["wall_ms"], rc["wall_ms"]),
                 "rc_vs_reference": ratio(ref["wall_ms"], rc["wall_ms"]) if ref else float("nan"),
                 "rc_equals_brute": open(rc["image"], "rb").read() == open(brute["image"], "rb").read(),
                 "selection": rc["selection"]}
            if ref and not args.no_image_check:
                a = grey_over_black(*png_read(rc["image"]))
                b = grey_over_black(*png_read(ref["image"]))
                g["vs_reference"] = image_difference(a, b)
            groups.append(g)
            for m, r in results.items():
                rows.append(dict(case=case, size=size, **r))
    return rows, groups


def print_part1(rows, groups, args):
    print(f"\n## rc, rc-brute, reference: median per frame over {args.frames} frames "
          f"({args.orbit:g} degrees of orbit from azimuth {args.azimuth:g}, elevation "
          f"{args.elevation:g}), {args.threads} threads")
    print("\nTimes in ms; template, projection and sampling are CPU ms summed over threads; "
          "setup is opening and extraction, once per run.\n")
    print("| case | size | method | ms/frame | template | projection | sampling | samples | "
          "setup ms | peak RSS MiB |")
    print("| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        print(f"| {r['case']} | {r['size']}x{r['size']} | {r['method']} | {fmt(r['wall_ms'])} | "
              f"{fmt(r['template_ms'], 2)} | {fmt(r['projection_cpu_ms'])} | "
              f"{fmt(r['sampling_cpu_ms'])} | {r['samples'] / 1e6:.2f} M | {fmt(r['setup_ms'], 0)} | "
              f"{fmt(r['peak_rss_mib'], 0)} |")
    print("\n| case | size | projection speedup (brute / rc) | total speedup (brute / rc) | "
          "rc vs reference (ref / rc) | rc = rc-brute image | rc vs reference image (grey MAE, max, >16) |")
    print("| --- | --- | ---: | ---: | ---: | --- | --- |")
    for g in groups:
        d = g.get("vs_reference")
        diff = (f"{d['mae']:.2f}, {d['max']}, {100 * d['over16']:.2f}%" if d else "n/a")
        print(f"| {g['case']} | {g['size']}x{g['size']} | {fmt(g['projection_speedup'], 2)}x | "
              f"{fmt(g['total_speedup'], 2)}x | {fmt(g['rc_vs_reference'], 2)}x | "
              f"{'identical' if g['rc_equals_brute'] else 'DIFFERENT'} | {diff} |")
    notes = sorted({(g['case'], g['selection']) for g in groups})
    for case, note in notes:
        print(f"- {case}: {note}")


def write_csv(path, rows, groups):
    by_group = {(g["case"], g["size"]): g for g in groups}
    fields = ["case", "size", "method", "wall_ms", "template_ms", "projection_cpu_ms",
              "sampling_cpu_ms", "samples", "blocks", "setup_ms", "peak_rss_mib",
              "projection_speedup", "total_speedup", "rc_vs_reference", "rc_equals_brute",
              "ref_image_mae", "image", "command"]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            g = by_group[(r["case"], r["size"])]
            d = g.get("vs_reference")
            w.writerow(dict(r, projection_speedup=f"{g['projection_speedup']:.4f}",
                            total_speedup=f"{g['total_speedup']:.4f}",
                            rc_vs_reference=f"{g['rc_vs_reference']:.4f}",
                            rc_equals_brute=int(g["rc_equals_brute"]),
                            ref_image_mae=f"{d['mae']:.4f}" if d else ""))


# --- Part 2: VolPack ---------------------------------------------------------------------

def compile_volpack(root, work, log):
    src = os.path.join(root, "bench", "volpack", "vp_render.c")
    exe = os.path.join(work, "vp_render")
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None or not os.path.exists("/usr/include/volpack.h"):
        log("(skipping VolPack: needs gcc and libvolpack1-dev)")
        return None
    run([gcc, "-O2", "-Wall", "-o", exe, src, "-lvolpack", "-lm"])
    return exe


def volpack_case(name, raw, dims, header, octv, args, bindir, work, exe):
    octrender = os.path.join(bindir, "octrender")
    lo, hi = info(octrender, octv)["value_range"]
    pgm = os.path.join(work, f"vp_{name}.pgm")
    size = args.volpack_size
    common_view = ["--azimuth", str(args.azimuth), "--elevation", str(args.elevation)]
    res = {"case": name, "dims": dims, "lo": lo, "hi": hi, "size": size, "rows": []}
    for min_opacity in (0.0, 0.05):
        out = pgm if min_opacity == 0 else pgm[:-4] + "_minop.pgm"
        cmd = [exe, "--input", raw, "--dims", ",".join(map(str, dims)), "--header", str(header),
               "--lo", f"{lo:g}", "--hi", f"{hi:g}", "--size", f"{size}x{size}",
               "--runs", str(args.volpack_runs), "--warmup", "1",
               "--min-opacity", str(min_opacity), "-o", out] + common_view
        j = json.loads(run(cmd, capture_output=True, text=True).stdout)
        label = "VolPack" + (f" (min voxel opacity {min_opacity:g})" if min_opacity else "")
        res["rows"].append({"renderer": label, "threads": 1, "ms": j["frame_ms_median"],
                            "render_only_ms": j["render_ms_median"],
                            "setup_ms": j["load_ms"] + j["normals_ms"] + j["classify_ms"],
                            "peak_rss_mib": j["peak_rss_mib"], "image": out,
                            "command": " ".join(cmd)})
    # octrender: the same view repeated, frame 0 a warm-up.
    for threads in sorted({1, args.threads}):
        png = os.path.join(work, f"oct_{name}_t{threads}.png")
        stats = os.path.join(work, f"stats_vp_{name}_t{threads}.json")
        cmd = [octrender, "render", octv, "-o", png, "--method", "rc", "--preset", "ramp",
               "--size", f"{size}x{size}", "--frames", str(args.volpack_runs + 1), "--orbit", "0",
               "--threads", str(threads), "--stats-json", stats, "-q"] + full_resolution(octrender) + common_view + \
            force_flag(octrender, "render")
        run(cmd)
        with open(stats) as f:
            j = json.load(f)
        walls = [fr["wall_ms"] for fr in j["frames"][1:]]
        res["rows"].append({"renderer": f"octrender rc", "threads": threads,
                            "ms": statistics.median(walls), "render_only_ms": float("nan"),
                            "setup_ms": j.get("open_ms", 0) + j.get("extract_ms", 0),
                            "peak_rss_mib": j["peak_rss_mib"], "image": png[:-4] + "_0000.png",
                            "command": " ".join(cmd), "selection": j.get("selection", "")})
    # Images: octrender over black as grey, VolPack's PGM, and a side-by-side.
    oct_img = res["rows"][-1]["image"]
    w, h, ch, px = png_read(oct_img)
    a = grey_over_black(w, h, ch, px)
    vw, vh, b = pgm_read(pgm)
    vp_png = pgm[:-4] + ".png"
    png_write(vp_png, vw, vh, 1, b)
    res["vp_png"] = vp_png
    if (vw, vh) == (w, h):
        res["diff"] = image_difference(a, b)
        side = bytearray()
        for y in range(h):
            ra, rb = a[y * w:(y + 1) * w], b[y * w:(y + 1) * w]
            side += ra + rb + bytearray(min(255, 4 * abs(p - q)) for p, q in zip(ra, rb))
        res["side_by_side"] = os.path.join(work, f"compare_{name}.png")
        png_write(res["side_by_side"], 3 * w, h, 1, side)
    return res


def part2(args, root, bindir, work, log):
    exe = compile_volpack(root, work, log)
    if exe is None:
        return []
    octbuild, octrender = os.path.join(bindir, "octbuild"), os.path.join(bindir, "octrender")
    results = []
    if os.path.exists(BRAINSMALL):
        # A selection over the ramp's whole support (octrender suggests it otherwise).
        octv = os.path.join(work, "brainsmall.octv")
        base = [octbuild, BRAINSMALL, "--dims", ",".join(map(str, BRAINSMALL_DIMS)),
                "--header", str(BRAINSMALL_HEADER), "-o", octv, "--force", "-q"]
        run(base)
        lo, hi = info(octrender, octv)["value_range"]
        run(base + ["--range", f"ramp={lo:g}:{hi:g}"])
        results.append(volpack_case("brainsmall", BRAINSMALL, BRAINSMALL_DIMS, BRAINSMALL_HEADER,
                                    octv, args, bindir, work, exe))
    if os.path.exists(CH2):
        ch2 = os.path.join(work, "ch2_volpack.octv")  # leaves the orbit's ch2.octv alone
        run([octbuild, CH2, "-o", ch2, "--range", "brain=30:255", "--force", "-q"])
        raw = os.path.join(work, "ch2.raw")
        run([octbuild, "export", ch2, "-o", raw, "--force", "-q"])
        dims = tuple(int(d) for d in info(octrender, ch2)["dims"])
        lo, hi = info(octrender, ch2)["value_range"]
        octv = os.path.join(work, "ch2_ramp.octv")
        run([octbuild, CH2, "-o", octv, "--range", f"ramp={lo:g}:{hi:g}", "--force", "-q"])
        results.append(volpack_case("ch2", raw, dims, 0, octv, args, bindir, work, exe))
    return results


def print_part2(results, args):
    if not results:
        return
    print(f"\n## VolPack peer: ramp opacity over the value range, {args.volpack_size}x"
          f"{args.volpack_size}, azimuth {args.azimuth:g}, elevation {args.elevation:g}, "
          f"median of {args.volpack_runs} renders after a warm-up")
    print("\nVolPack: classified volume (vpClassifyVolume), shade table and "
          "vpRenderClassifiedVolume per frame, single-threaded; setup = load + normals + "
          "classification. octrender: rc --preset ramp, the same view repeated.\n")
    print("| volume | renderer | threads | ms/frame | setup ms | peak RSS MiB | octrender rc / this |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: |")
    for res in results:
        octs = {r["threads"]: r["ms"] for r in res["rows"] if r["renderer"] == "octrender rc"}
        best = min(octs.values())
        dims = "x".join(map(str, res["dims"]))
        for r in res["rows"]:
            print(f"| {res['case']} ({dims}, ramp {res['lo']:g}..{res['hi']:g}) | {r['renderer']} | "
                  f"{r['threads']} | {fmt(r['ms'], 2)} | {fmt(r['setup_ms'], 0)} | "
                  f"{fmt(r['peak_rss_mib'], 0)} | {fmt(best / r['ms'], 2)}x |")
    for res in results:
        vp = res["rows"][0]["ms"]
        octs = {r["threads"]: r["ms"] for r in res["rows"] if r["renderer"] == "octrender rc"}
        ratios = ", ".join(f"{octs[t] / vp:.2f}x at {t} thread{'s' if t > 1 else ''}"
                           for t in sorted(octs))
        print(f"- {res['case']}: octrender rc takes {ratios} VolPack's time "
              f"(VolPack {vp:.2f} ms per frame, one thread)")
        d = res.get("diff")
        if d:
            print(f"  images: grey difference MAE {d['mae']:.2f}, RMSE {d['rmse']:.2f}, "
                  f"max {d['max']}, {100 * d['over16']:.1f}% of pixels off by more than 16/255")
        print(f"  octrender: {res['rows'][-1]['image']}")
        print(f"  VolPack:   {res['vp_png']}")
        if res.get("side_by_side"):
            print(f"  side by side (octrender | VolPack | 4 x difference): {res['side_by_side']}")


def write_volpack_csv(path, results):
    fields = ["case", "renderer", "threads", "ms", "render_only_ms", "setup_ms", "peak_rss_mib",
              "image", "command"]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for res in results:
            for r in res["rows"]:
                w.writerow(dict(r, case=res["case"]))


def print_targets(rows, groups, results):
    print("\n## Targets (reported, not asserted)")
    ch2 = [r for r in rows if r["case"] == "ch2-surface" and r["size"] == 512 and r["method"] == "rc"]
    if ch2:
        ms = ch2[0]["wall_ms"]
        print(f"- ch2 surface 512x512, rc: {ms:.1f} ms per frame (target <= 25): "
              f"{'met' if ms <= 25 else 'missed'}")
    for g in groups:
        if g["case"] == "vessels" and not math.isnan(g["rc_vs_reference"]):
            v = g["rc_vs_reference"]
            print(f"- vessels {g['size']}x{g['size']}: reference / rc = {v:.2f}x "
                  f"(target >= 5): {'met' if v >= 5 else 'missed'}")
    for g in groups:
        v = g["projection_speedup"]
        print(f"- {g['case']} {g['size']}x{g['size']}: projection phase, rc-brute / rc = {v:.2f}x "
              f"(target >= 3): {'met' if v >= 3 else 'missed'}")
    for res in results:
        vp = res["rows"][0]["ms"]
        octs = {r["threads"]: r["ms"] for r in res["rows"] if r["renderer"] == "octrender rc"}
        t = max(octs)
        print(f"- VolPack on {res['case']}: octrender rc / VolPack = {octs[t] / vp:.2f} "
              f"({t} threads against VolPack's one)")


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", default=os.path.join(root, "build"))
    ap.add_argument("--work", default=None, help="scratch folder (the vessels' reference needs "
                                                 "~4.5 GB of memory; files up to ~0.3 GB)")
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--orbit", type=float, default=360.0)
    ap.add_argument("--azimuth", type=float, default=30.0)
    ap.add_argument("--elevation", type=float, default=20.0)
    ap.add_argument("--sizes", default="300,512", help="square image sides, comma-separated")
    ap.add_argument("--datasets", default=",".join(CASES), help="comma-separated, of: "
                                                                + ", ".join(CASES))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--skip-reference", action="store_true",
                    help="skip the whole-volume reference (slow, and ~4.5 GB on the vessels)")
    ap.add_argument("--skip-volpack", action="store_true", help="skip the VolPack peer")
    ap.add_argument("--volpack-runs", type=int, default=10)
    ap.add_argument("--volpack-size", type=int, default=256)
    ap.add_argument("--no-image-check", action="store_true",
                    help="do not decode rc's and the reference's images to compare them")
    args = ap.parse_args()
    if args.frames < 1 or args.threads < 1 or args.volpack_runs < 1:
        sys.exit("rc_bench: --frames, --threads and --volpack-runs must be at least 1")
    bindir = os.path.join(args.build, "bin")
    if not os.path.exists(os.path.join(bindir, "octrender")):
        sys.exit(f"rc_bench: {bindir}/octrender is missing: build first (cmake --build {args.build})")
    work = args.work or tempfile.mkdtemp(prefix="rc-bench-")
    os.makedirs(work, exist_ok=True)
    started = time.time()
    # Run copies of the tools, so a rebuild while the bench runs does not mix builds.
    snapshot = os.path.join(work, "bin")
    os.makedirs(snapshot, exist_ok=True)
    for tool in ("octbuild", "octrender", "octsample"):
        shutil.copy2(os.path.join(bindir, tool), os.path.join(snapshot, tool))
    bindir = snapshot

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    print(f"# octrender benchmark\nmachine: {machine()}\nbuild: {build_type(args.build)}, "
          f"commit {git_rev(root)}\nwork: {work}")
    rows, groups = part1(args, bindir, work, log)
    if rows:
        print_part1(rows, groups, args)
        write_csv(os.path.join(work, "rc_bench.csv"), rows, groups)
    results = [] if args.skip_volpack else part2(args, root, bindir, work, log)
    print_part2(results, args)
    if results:
        write_volpack_csv(os.path.join(work, "rc_bench_volpack.csv"), results)
    print_targets(rows, groups, results)
    print(f"\nCSV: {os.path.join(work, 'rc_bench.csv')}" +
          (f", {os.path.join(work, 'rc_bench_volpack.csv')}" if results else ""))
    print(f"total time {time.time() - started:.0f} s; machine load average at the end: "
          f"{' '.join(open('/proc/loadavg').read().split()[:3])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

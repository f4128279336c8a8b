"""Charts and the Markdown report of bench/evaluate.py (matplotlib, from Debian's
python3-matplotlib, installed by scripts/setup.sh)."""
import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# The paper's figures (Tables 1-3, SGI R4400 150 MHz, 4 MB texture memory).
PAPER_T1 = [  # dataset, mode, template, projection (without), sampling, total (without), speedup
    ("CT Head", "translucent", 0.017, 1.27, 13.25, 9.28, 10.57, 22.53, 2.13),
    ("CT Head", "skull", 0.017, 1.24, 12.89, 5.62, 6.88, 18.51, 2.69),
    ("MRI Brain", "surface", 0.021, 0.823, 13.07, 3.81, 4.66, 16.89, 3.63),
    ("Engine", "surface", 0.019, 1.02, 13.52, 4.27, 5.31, 17.79, 3.35),
    ("Knot", "surface", 0.019, 0.625, 6.69, 2.73, 3.37, 9.42, 2.79),
    ("Human Vessels", "translucent", 0.004, 0.34, 6.78, 1.28, 1.62, 8.06, 4.96),
]
PAPER_T2 = [  # dataset, mode, template, pasting (without), binding+blending, total (without), speedup
    ("CT Head", "translucent", 0.019, 0.092, 4.40, 0.713, 0.824, 5.11, 6.21),
    ("CT Head", "skull", 0.017, 0.087, 4.12, 0.712, 0.816, 4.83, 5.92),
    ("MRI Brain", "surface", 0.021, 0.192, 3.28, 0.33, 0.543, 3.61, 6.65),
    ("Engine", "surface", 0.027, 0.09, 4.02, 0.563, 0.68, 4.58, 6.74),
    ("Knot", "surface", 0.02, 0.289, 3.19, 0.55, 0.859, 3.74, 4.36),
]
PAPER_T3 = [  # dataset, dims, raw MB, octree MB, total MB, blocks, octree s, selection s, texture s
    ("CT Head", "256x256x113", 7.06, 3.07, 6.2, 2056, 25, 8.5, 8.18),
    ("MRI Brain", "256x256x109", 6.81, 1.99, 4.02, 1750, 28, 7.5, 7.21),
    ("Engine", "256x256x110", 6.87, 1.80, 3.81, 1943, 24, 7.1, 7.42),
    ("Knot", "256x256x256", 16, 2.37, 3.13, 958, 31, 6.8, 9.21),
    ("Human Vessels", "419x419x1218", 204, 1.36, 1.88, 3190, 182, 4.5, None),
]

MARKERS = {"rc": "o", "rc-brute": "s", "reference": "^", "tm": "D", "tm-brute": "v", "tm-post": "P",
           "volpack": "*", "vtk-gpu": "X", "vtk-cpu": "x", "rc-sparse": "p", "rc-blend": "h",
           "rc-lod": "<", "rc-lod1": ">"}
COLOURS = {"rc": "tab:blue", "rc-brute": "tab:cyan", "reference": "tab:green", "tm": "tab:red",
           "tm-brute": "tab:orange", "tm-post": "tab:brown", "volpack": "tab:purple",
           "vtk-gpu": "tab:olive", "vtk-cpu": "tab:gray", "rc-sparse": "tab:pink",
           "rc-blend": "black", "rc-lod": "gold", "rc-lod1": "darkgoldenrod"}


def pareto(points):
    """The points no other point beats in both time and error (lower is better)."""
    best, front = math.inf, []
    for ms, err, p in sorted(points, key=lambda t: (t[0], t[1])):
        if err < best:
            best = err
            front.append((ms, err, p))
    return front


def chart_time_error(ev):
    cases = sorted({(r["case"], r["size"]) for r in ev.c1})
    n = len(cases)
    cols = 3 if n > 4 else 2
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.2 * rows), squeeze=False)
    fronts = {}
    for ax, (case, size) in zip(axes.flat, cases):
        pts = [r for r in ev.c1 if r["case"] == case and r["size"] == size and r["rmse"] > 0]
        for m in MARKERS:
            sel = [r for r in pts if r["method"] == m]
            if not sel:
                continue
            ax.scatter([r["ms"] for r in sel], [r["rmse"] for r in sel], marker=MARKERS[m],
                       color=COLOURS[m], label=m, s=60 if m == "volpack" else 30, zorder=3)
            for r in sel:
                if not math.isnan(r["step"]):
                    ax.annotate(f"{r['step']:g}", (r["ms"], r["rmse"]), fontsize=6,
                                xytext=(3, 2), textcoords="offset points")
        front = pareto([(r["ms"], r["rmse"], r) for r in pts])
        fronts[(case, size)] = [p for _, _, p in front]
        ax.plot([f[0] for f in front], [f[1] for f in front], "k--", lw=0.8, zorder=2,
                label="Pareto frontier")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"{case}, {size}x{size}", fontsize=9)
        ax.set_xlabel("median ms per frame (log)")
        ax.set_ylabel("RMSE against ground truth (log)")
        ax.grid(True, which="both", lw=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("Time against error (labels: sampling step in voxels)", fontsize=11)
    fig.tight_layout()
    path = os.path.join(ev.out, "time_vs_error.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return fronts


def chart_tables(ev):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    ax = axes[0]
    labels = [f"{r['dataset']}\n{r['mode']}" for r in ev.t1]
    x = range(len(labels))
    ax.bar([i - 0.2 for i in x], [r["projection_ms"] for r in ev.t1], 0.4, label="projection, templates")
    ax.bar([i + 0.2 for i in x], [r["projection_brute_ms"] for r in ev.t1], 0.4, label="projection, brute force")
    ax.set_xticks(list(x), labels, fontsize=7)
    ax.set_ylabel("CPU ms per frame (summed over threads)")
    ax.set_title("Table 1 (rc, 300x300): block projection", fontsize=9)
    ax.legend(fontsize=7)
    ax = axes[1]
    labels = [f"{r['dataset']}\n{r['mode']}" for r in ev.t2]
    x = range(len(labels))
    ax.bar([i - 0.2 for i in x], [r["pasting_ms"] for r in ev.t2], 0.4, label="pasting, templates")
    ax.bar([i + 0.2 for i in x], [r["pasting_brute_ms"] for r in ev.t2], 0.4, label="plane/box intersection")
    ax.set_xticks(list(x), labels, fontsize=7)
    ax.set_ylabel("ms per frame")
    ax.set_title("Table 2 (tm, 512x512): polygon generation", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(ev.out, "tables.png"), dpi=110)
    plt.close(fig)


def chart_economy(ev):
    fig, axes = plt.subplots(1, 4, figsize=(18, 4))
    for ax, study, xlabel in zip(axes, ("range", "subvolume", "image", "window"),
                                 ("share of the value range the transfer function covers",
                                  "share of the volume's x extent rendered",
                                  "image side, same view (pixels)",
                                  "image side, same pixel size (pixels)")):
        ax2 = ax.twinx()
        for brick, lod, style in ((32, "0", "-"), (16, "0", ":"), (32, "auto", "--")):
            rows = sorted((r for r in ev.econ if r["study"] == study and r.get("brick", 32) == brick
                           and r.get("lod", "0") == lod), key=lambda r: r["x"])
            if not rows:
                continue
            xs = [r["x"] for r in rows]
            tag = f" ({brick}^3 bricks)" if study in ("subvolume", "window") else ""
            tag += " (--lod auto)" if lod == "auto" else ""
            ax.plot(xs, [r["bytes_decompressed"] / r["raw_bytes"] for r in rows], "o" + style,
                    color="tab:blue", label="decompressed / raw" + tag)
            ax.plot(xs, [r["bytes_held"] / (16 * r["raw_bytes"]) for r in rows], "s" + style,
                    color="tab:green", label="block memory / (16 B x raw voxels)" + tag)
            ax2.plot(xs, [r["ms"] for r in rows], "^" + style, color="tab:red", label="ms per frame" + tag)
        ax2.set_ylabel("ms per frame", color="tab:red")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("share of the raw volume")
        ax.set_ylim(0, 1.05)
        if study in ("image", "window"):
            ax.set_xscale("log", base=2)
            ax2.set_yscale("log")
        else:
            ax2.set_ylim(bottom=0)
        ax.set_title(f"ch2, rc: {study}", fontsize=9)
        ax.legend(fontsize=6, loc="best")
        ax.grid(True, lw=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(ev.out, "economy.png"), dpi=110)
    plt.close(fig)


def f(x, d=1):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    return f"{x:.{d}f}"


def write(ev):
    fronts = chart_time_error(ev)
    chart_tables(ev)
    chart_economy(ev)
    h = ev.header
    L = []
    L.append("# octvol evaluation: speed against accuracy\n")
    L.append(f"- machine: {h['machine']}")
    L.append(f"- build: {h['build']}, commit {h['commit']}; {h['threads']} threads; generated {h['date']} "
             f"in {h['seconds'] / 60:.1f} minutes by `bench/evaluate.py{' --quick' if ev.args.quick else ''}`")
    L.append(f"- every time is the median over frames 1..{ev.args.frames - 1} of the same view "
             "(frame 0 is a warm-up: extraction, TM classification and uploads, shader compilation)\n")

    L.append("## 1. Time against error\n")
    L.append("View: azimuth 30, elevation 20, parallel projection, zoom 1, for every method and the "
             "ground truth. Transfer functions: the presets over each file's value range "
             "(lib/shade/TRANSFER_FUNCTIONS.md); surface cases shaded (four lights, Zucker-Hummel "
             "gradients), the Marschner-Lobb case unshaded. Ground truth: the reference raycaster at "
             f"step 1/8 with 4x4 supersampled pixels and no early termination; for Marschner-Lobb, "
             "the analytic function rendered the same way, so its errors include reconstruction "
             "from 64^3 voxels. VolPack (shear-warp, one thread) renders the ramp cases (not the "
             "vessels, whose ramp from 0 would select the whole 214-million-voxel box) with the "
             "same view, the ramp opacity over the same range, grey colour and matching lights "
             "(bench/volpack/vp_render.c says what differs); it is compared in RGB over black. "
             "vtk-gpu and vtk-cpu are VTK 9's GPU raycast mapper (on the same llvmpipe as tm) and "
             "its fixed-point CPU raycast mapper (VTK's default threads), with the same view, the "
             "presets' colours and opacities, the same opacity correction per step and the four "
             "lights as far as VTK's shading allows (bench/vtk_render.py says what differs), "
             "for the cases read from raw voxels, also compared in RGB over black. "
             "rc-sparse is rc with `--ray-spacing auto`: rays one projected voxel apart (one per "
             "pixel where pixels exceed voxels), pixels between blended bilinearly, and pixels "
             "whose four rays differ by more than 32/255 (the default) cast on their own; rc-blend is the same "
             "without that refinement (`--refine 255`). "
             "rc-lod is rc with `--lod auto` (the default): the coarsest level of the file's resolution "
             "pyramid whose voxel, projected, is no larger than a pixel (level 0, and so rc's point, "
             "where the image's pixels are no larger than the voxels); rc-lod1 always draws level 1 "
             "(voxels 2x2x2 of level 0). Every other series draws level 0 (`--lod 0`). "
             "tm-post is tm with `--texture-format value`: the textures hold voxel values and the "
             "shader classifies each interpolated value with the raycaster's table "
             "(post-classification), where tm classifies voxels into RGBA textures first, as the "
             "paper does. Error: RMSE over premultiplied RGBA in [0, 1].\n")
    L.append("![time against error](time_vs_error.png)\n")
    L.append("| case | size | method | step | ms/frame | RMSE | PSNR dB | SSIM | on the Pareto frontier |")
    L.append("| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | --- |")
    for r in sorted(ev.c1, key=lambda r: (r["case"], r["size"], r["method"], str(r["step"]))):
        on = any(p is r for p in fronts.get((r["case"], r["size"]), []))
        L.append(f"| {r['case']} | {r['size']} | {r['method']} | {f(r['step'], 2)} | {f(r['ms'])} | "
                 f"{r['rmse']:.5f} | {f(r['psnr_db'])} | {r['ssim']:.4f} | {'yes' if on else ''} |")
    L.append("")
    for (case, size), front in sorted(fronts.items()):
        L.append(f"- {case} {size}: frontier " + ", ".join(
            f"{p['method']}@{f(p['step'], 2)} ({f(p['ms'])} ms, RMSE {p['rmse']:.4f})" for p in front))
    # Cases whose rc error hardly moves from step 2 to step 0.5: the error is not along
    # the ray but across the pixel.
    flat = []
    for key in sorted({(r["case"], r["size"]) for r in ev.c1}):
        e = {r["step"]: r["rmse"] for r in ev.c1 if (r["case"], r["size"]) == key and r["method"] == "rc"}
        if 0.5 in e and 2.0 in e and e[0.5] > 0 and e[2.0] / e[0.5] < 1.1:
            flat.append(f"{key[0]} {key[1]} ({e[2.0]:.4f} at step 2, {e[0.5]:.4f} at 0.5)")
    # Cases where tm-post (every slice composited, as in the truth) beats rc at the same
    # fine step: what separates them is rc's early termination.
    early = []
    for key in sorted({(r["case"], r["size"]) for r in ev.c1}):
        e = {r["method"]: r["rmse"] for r in ev.c1
             if (r["case"], r["size"]) == key and r["step"] == 0.5}
        if "rc" in e and "tm-post" in e and e["tm-post"] < 0.8 * e["rc"]:
            early.append(f"{key[0]} {key[1]} (rc {e['rc']:.4f}, tm-post {e['tm-post']:.4f})")
    if early:
        L.append("\nWhere tm-post's error at step 0.5 is clearly below rc's, the difference is rc's "
                 "early ray termination (at opacity 0.99 before issue 16, 1 - 1/512 since): tm-post samples the same positions and "
                 "classifies the same way, but composites every slice, as the truth does. Those "
                 "cases: " + "; ".join(early) + ".")
    if flat:
        L.append("\nWhere rc's error moves less than 10% from step 2 to step 0.5, it does not come from "
                 "the step: one ray per pixel against the truth's 4x4 aliases thin structures, which only "
                 "more rays per pixel (`--supersample`) would remove. Those cases: " + "; ".join(flat) + ".")
    L.append("")

    L.append("## 2. The paper's tables on this machine\n")
    L.append("The paper: C++ and OpenGL on an SGI R4400 at 150 MHz, 64 MB of memory, 4 MB of texture "
             "memory; seconds. Here: milliseconds, 2 cores; rc phases are CPU time summed over threads, "
             "tm is wall time with Mesa's llvmpipe (CPU rasterization) for the GL.\n")
    L.append("### Table 1: raycasting, 300x300 (with templates / without)\n")
    L.append("| dataset | mode | blocks | template ms | projection ms | sampling ms | total ms | projection speedup | total speedup |")
    L.append("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in ev.t1:
        L.append(f"| {r['dataset']} | {r['mode']} | {r['blocks']} | {f(r['template_ms'], 3)} | "
                 f"{f(r['projection_ms'])} / {f(r['projection_brute_ms'])} | {f(r['sampling_ms'])} | "
                 f"{f(r['total_ms'])} / {f(r['total_brute_ms'])} | "
                 f"{r['projection_brute_ms'] / r['projection_ms']:.2f}x | {r['total_brute_ms'] / r['total_ms']:.2f}x |")
    L.append("\nThe paper's Table 1 (seconds):\n")
    L.append("| dataset | mode | template | projection | sampling | total | projection speedup | total speedup |")
    L.append("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for d, m, t, p, pb, s, tot, totb, sp in PAPER_T1:
        L.append(f"| {d} | {m} | {t} | {p} / {pb} | {s} | {tot} / {totb} | {pb / p:.1f}x | {sp} |")
    mean_proj = sum(r["projection_brute_ms"] / r["projection_ms"] for r in ev.t1) / max(1, len(ev.t1))
    L.append(f"\nDifference that matters: the paper's templates cut block projection 10-20x "
             f"and the total 2.1-5x; here projection gains {mean_proj:.1f}x on average and the "
             "total much less. A 1990s CPU paid dearly for a ray/box intersection; a current one does "
             "it in a few nanoseconds, about what fetching and trimming a template interval costs, and "
             "both paths here pay the same exact trim at block faces (which is what makes rc and "
             "rc-brute bit-identical). Sampling dominates both then and now.\n")
    L.append("### Table 2: texture mapping, 512x512 (with templates / without)\n")
    L.append("| dataset | mode | blocks | template ms | pasting ms | binding+blending ms | total ms | pasting speedup | total speedup | 4 MB budget: ms (upload, binding+blending), uploads, evictions |")
    L.append("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
    for r in ev.t2:
        L.append(f"| {r['dataset']} | {r['mode']} | {r['blocks']} | {f(r['template_ms'], 3)} | "
                 f"{f(r['pasting_ms'], 2)} / {f(r['pasting_brute_ms'], 2)} | {f(r['bind_blend_ms'])} | "
                 f"{f(r['total_ms'])} / {f(r['total_brute_ms'])} | "
                 f"{r['pasting_brute_ms'] / r['pasting_ms']:.1f}x | {r['total_brute_ms'] / r['total_ms']:.2f}x | "
                 f"{f(r['budget_4mb_ms'])} ({f(r['budget_4mb_upload_ms'])}, {f(r['budget_4mb_bind_blend_ms'])}), "
                 f"{r['budget_4mb_uploads']:.0f}, {r['budget_4mb_evictions']:.0f} |")
    L.append("\nThe paper's Table 2 (seconds):\n")
    L.append("| dataset | mode | template | pasting | binding+blending | total | pasting speedup | total speedup |")
    L.append("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for d, m, t, p, pb, bb, tot, totb, sp in PAPER_T2:
        L.append(f"| {d} | {m} | {t} | {p} / {pb} | {bb} | {tot} / {totb} | {pb / p:.0f}x | {sp} |")
    L.append("\nDifference that matters: the paper's pasting speedup (11-48x) carried its total (4.4-6.7x) "
             "because its brute-force intersection took seconds while hardware blended in a fraction of "
             "one. Here polygon generation is milliseconds either way and the total is dominated by "
             "binding and blending, which llvmpipe does on the CPU, so the total speedup is near 1.\n")
    if ev.t2:
        extra = [r["budget_4mb_ms"] / r["total_ms"] - 1 for r in ev.t2]
        cheaper = [1 - r["budget_4mb_bind_blend_ms"] / r["bind_blend_ms"] for r in ev.t2]
        span = lambda v, fmt: (f"{100 * min(v):{fmt}}%" if round(100 * min(v)) == round(100 * max(v))
                               else f"{100 * min(v):{fmt}}% to {100 * max(v):{fmt}}%")
        line = (f"The 4 MB budget re-uploads every block every frame (the paper's swapping): "
                f"{span(extra, '+.0f')} frame time here.")
        if all(r["budget_4mb_ms"] - r["total_ms"] < r["budget_4mb_upload_ms"] for r in ev.t2) and \
                min(cheaper) > 0:
            line += (f" That is less than the uploads themselves take, because binding and blending "
                     f"get {span(cheaper, '.0f')} cheaper, most likely "
                     f"since a texture uploaded just before its draw is still in the CPU's cache "
                     f"when llvmpipe samples it, where tens of MB of resident textures are not.")
        L.append(line + "\n")
    L.append("![tables](tables.png)\n")
    L.append("### Table 3: memory and preprocessing\n")
    L.append("| dataset | dims | raw MB | file MB | octree MB | blocks MB | textures MB | image MB | templates MB | total MB | blocks | octree s | selection s | texture s | build total s | peak RSS MB |")
    L.append("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in ev.t3:
        total = r["octree_mb"] + r["blocks_mb"] + r["image_mb"] + r["templates_mb"]
        L.append(f"| {r['dataset']} | {r['dims']} | {f(r['raw_mb'], 2)} | {f(r['file_mb'], 2)} | "
                 f"{f(r['octree_mb'], 3)} | {f(r['blocks_mb'], 1)} | {f(r['texture_mb'], 1)} | "
                 f"{f(r['image_mb'], 2)} | {f(r['templates_mb'], 3)} | {f(total, 1)} | {r['blocks']} | "
                 f"{f(r['octree_s'], 3)} | {f(r['selection_s'], 3)} | {f(r['texture_s'], 2)} | "
                 f"{f(r['total_build_s'], 2)} | {f(r['peak_rss_mb'], 0)} |")
    L.append("\nThe paper's Table 3:\n")
    L.append("| dataset | dims | raw MB | octree MB | total MB | blocks | octree s | selection s | texture s |")
    L.append("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for d, dims, raw, octree, total, blocks, os_, ss, ts in PAPER_T3:
        L.append(f"| {d} | {dims} | {raw} | {octree} | {total} | {blocks} | {os_} | {ss} | {ts if ts else 'n/a'} |")
    L.append("\nDifference that matters: the paper's total memory stayed below the raw volume; octrender "
             "keeps 16 bytes per block voxel (a float value and a float gradient, extracted once so "
             "that every frame and every path reads the same numbers), so its block memory exceeds "
             "the raw volume on dense data, while the file (octree and compressed bricks) stays at "
             "or below it. Preprocessing took the paper tens of seconds and takes milliseconds here.\n")

    L.append("## 3. Where methods fail\n")
    L.append("Each row is a GoogleTest in tests/eval/failure_cases_test.cpp, run by ctest as well; the "
             "measured figures are what the test recorded (gtest properties) in this run.\n")
    L.append("| test | passed | verdict | measured |")
    L.append("| --- | --- | --- | --- |")
    for r in ev.fail_rows:
        L.append(f"| {r['test']} | {'yes' if r['passed'] else '**no**'} | {r['verdict']} | {r['measured']} |")
    L.append("")

    L.append("## 4. What a frame touches\n")
    L.append("ch2 (rc, 256x256 unless said): bytes decompressed and block memory against the raw volume, "
             "and time, as the transfer function's range narrows (a stored selection per range), the "
             "subvolume shrinks (`--subvolume`, x extent), the image shrinks with the same view "
             "(fewer samples, the same blocks), and the image shrinks at the same pixel size (a window "
             "onto the middle of the scene, `--zoom 512/size`: blocks are extracted when a frame's "
             "footprint first reaches them, so a smaller window decompresses less). Bricks are "
             "decompressed whole, and each block's 2-voxel apron (its gradients' neighbours) reaches "
             "into the bricks beside it, so decompression falls in steps of whole brick columns: the "
             "subvolume and window studies run twice, on the default 32^3 bricks and on a copy built "
             "with `--brick 16`. Blocks too are kept whole (up to 32^3 here), so a subvolume narrower than "
             "a block still holds every block it meets.\n")
    L.append("![economy](economy.png)\n")
    L.append("| study | x | bricks | lod | decompressed MB | decompressed / raw | blocks extracted | block memory MB | ms/frame | samples |")
    L.append("| --- | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in ev.econ:
        L.append(f"| {r['study']} | {r['x']:g} | {r.get('brick', 32)}^3 | {r.get('lod', '0')} | "
                 f"{r['bytes_decompressed'] / 1e6:.2f} | "
                 f"{r['bytes_decompressed'] / r['raw_bytes']:.3f} | {r['blocks']} | {r['bytes_held'] / 1e6:.1f} | "
                 f"{f(r['ms'])} | {r['samples']:.0f} |")
    if getattr(ev, "sparse_rows", None):
        L.append("\nA sparse volume: the vessels in their own box against the same vessels in a box 2x "
                 "wider in x and y, rendered at the same pixel size (512x512, rc):\n")
        L.append("| box | dims | voxels | ms/frame | samples | blocks | decompressed MB | block memory MB | peak RSS MiB |")
        L.append("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
        for r in ev.sparse_rows:
            L.append(f"| {r['box']} | {r['dims']} | {r['voxels']} | {f(r['ms'])} | {r['samples']:.0f} | "
                     f"{r['blocks']} | {r['bytes_decompressed'] / 1e6:.1f} | {r['bytes_held'] / 1e6:.1f} | "
                     f"{f(r['peak_rss_mib'], 0)} |")
        a, b = ev.sparse_rows
        L.append(f"\n4x the voxels in the box cost {b['ms'] / a['ms']:.2f}x the time and "
                 f"{b['bytes_held'] / max(1, a['bytes_held']):.2f}x the block memory.\n")
    L.append("## Files\n")
    for name in sorted(os.listdir(ev.out)):
        if name.endswith((".csv", ".png")):
            L.append(f"- `{name}`")
    with open(os.path.join(ev.out, "report.md"), "w") as fh:
        fh.write("\n".join(L) + "\n")

#!/usr/bin/python3
"""octbuild's readers raced on the same voxels (issue 15).

One synthetic volume (octsample vessels, uint8) is written as raw, NIfTI-1 (.nii and
.nii.gz), NIfTI-2, NRRD (raw and gzip), a multi-page TIFF, a numbered TIFF series,
HDF5 (h5py, contiguous) and as int32 and float64 NIfTI-1 (wide types, which octbuild
scans once and then stores as uint8 without loss). Each is converted by octbuild
--runs times, interleaved; the script prints the median wall time, the input rate and
the ratio to raw, and checks that every .octv exports the same voxels as the raw file.
A second table times multi-page TIFFs of a growing page count (libtiff's page seek).

Needs /usr/bin/python3 with numpy, nibabel, h5py and OpenImageIO's module (the
packages scripts/setup.sh installs). Asserts nothing; ctest never runs it.

  bench/input_bench.py                    # 512x512x256 (64 MiB), 3 runs: about a minute
  bench/input_bench.py --dims 256,256,128 --runs 5
"""
import argparse
import gzip
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402


def write_nrrd(path, vol, encoding):
    z, y, x = vol.shape
    header = ("NRRD0004\ntype: uint8\ndimension: 3\nsizes: %d %d %d\n"
              "space: left-posterior-superior\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n"
              "space origin: (0,0,0)\nencoding: %s\n\n" % (x, y, z, encoding))
    data = vol.tobytes()
    with open(path, "wb") as f:
        f.write(header.encode())
        f.write(gzip.compress(data, 1) if encoding == "gzip" else data)


def write_tiff(path, slices):
    import OpenImageIO as oiio
    out = oiio.ImageOutput.create(path)
    specs = [oiio.ImageSpec(s.shape[1], s.shape[0], 1, "uint8") for s in slices]
    out.open(path, specs)
    for i, s in enumerate(slices):
        if i:
            out.open(path, specs[i], "AppendSubimage")
        out.write_image(s.reshape(s.shape[0], s.shape[1], 1))  # (h, w, c): a 2-D array is misread
    out.close()


def make_inputs(work, vol):
    import h5py
    import nibabel as nib
    xyz = np.ascontiguousarray(vol.transpose(2, 1, 0))  # nibabel's (x, y, z)
    inputs = {}
    raw = os.path.join(work, "v.raw")
    vol.tofile(raw)
    z, y, x = vol.shape
    inputs["raw"] = [raw, "--dims", f"{x},{y},{z}", "--type", "uint8"]
    for name, img in (("nifti1.nii", nib.Nifti1Image(xyz, np.eye(4))),
                      ("nifti1.nii.gz", nib.Nifti1Image(xyz, np.eye(4))),
                      ("nifti2.nii", nib.Nifti2Image(xyz, np.eye(4))),
                      ("int32.nii", nib.Nifti1Image(xyz.astype(np.int32), np.eye(4))),
                      ("float64.nii", nib.Nifti1Image(xyz.astype(np.float64), np.eye(4)))):
        path = os.path.join(work, name)
        nib.save(img, path)
        inputs[name] = [path]
    for enc in ("raw", "gzip"):
        path = os.path.join(work, f"v-{enc}.nrrd")
        write_nrrd(path, vol, enc)
        inputs[f"nrrd {enc}"] = [path]
    path = os.path.join(work, "multi.tif")
    write_tiff(path, list(vol))
    inputs["tiff multi-page"] = [path]
    series = os.path.join(work, "series")
    os.makedirs(series, exist_ok=True)
    for i, s in enumerate(vol):
        write_tiff(os.path.join(series, "z_%04d.tif" % i), [s])
    inputs["tiff series"] = [os.path.join(series, "z_%04d.tif")]
    path = os.path.join(work, "v.h5")
    with h5py.File(path, "w") as f:
        f["data"] = vol
    inputs["hdf5"] = [path + ":/data"]
    return inputs, raw


def build(octbuild, args, out):
    t = time.perf_counter()
    subprocess.run([octbuild, *args, "-o", out, "-q", "-f", "--no-xdmf"], check=True)
    return time.perf_counter() - t


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", default=os.path.join(os.path.dirname(__file__), "..", "build"))
    p.add_argument("--dims", default="512,512,256")
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--work", default=None)
    p.add_argument("--tiff-pages", default="64,256,1024")
    a = p.parse_args()
    build_dir = os.path.abspath(a.build)
    bin_dir = os.path.join(build_dir, "bin")
    octbuild = os.path.join(bin_dir, "octbuild")
    work = a.work or tempfile.mkdtemp(prefix="octvol-input-bench-")
    os.makedirs(work, exist_ok=True)
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    print(benchlib.machine())
    print(f"build {build_dir} ({benchlib.build_type(build_dir)}), commit {benchlib.git_rev(root)}; work {work}")

    x, y, z = (int(v) for v in a.dims.split(","))
    raw_sample = os.path.join(work, "sample.raw")
    subprocess.run([os.path.join(bin_dir, "octsample"), "vessels", "--dims", f"{x},{y},{z}",
                    "-o", raw_sample, "-f"], check=True, capture_output=True)
    vol = np.fromfile(raw_sample, dtype=np.uint8).reshape(z, y, x)
    inputs, raw = make_inputs(work, vol)
    mb = vol.nbytes / 1e6

    times = {name: [] for name in inputs}
    for _ in range(a.runs):  # interleaved: each run converts every input once
        for name, args in inputs.items():
            times[name].append(build(octbuild, args, os.path.join(work, "out.octv")))
            if len(times[name]) == 1:  # the voxels, checked once per input
                exported = os.path.join(work, "out.raw")
                subprocess.run([octbuild, "export", "-q", "-f", os.path.join(work, "out.octv"),
                                "-o", exported], check=True)
                same = open(exported, "rb").read() == open(raw, "rb").read()
                if not same:
                    print(f"MISMATCH: {name} does not give the raw file's voxels back")
    base = statistics.median(times["raw"])
    print(f"\n{x}x{y}x{z} uint8 ({mb:.1f} MB), median of {a.runs} interleaved runs, octbuild default flags")
    print(f"{'input':18} {'median s':>9} {'MB/s':>7} {'x raw':>6}")
    for name, ts in times.items():
        m = statistics.median(ts)
        print(f"{name:18} {m:9.3f} {mb / m:7.1f} {m / base:6.2f}")

    print("\nmulti-page TIFF, 128x128 uint8 pages: octbuild time against page count")
    print(f"{'pages':>6} {'median s':>9} {'ms/page':>8}")
    for pages in (int(v) for v in a.tiff_pages.split(",")):
        path = os.path.join(work, f"pages{pages}.tif")
        write_tiff(path, [np.full((128, 128), i % 251, np.uint8) for i in range(pages)])
        ts = [build(octbuild, [path], os.path.join(work, "pages.octv")) for _ in range(a.runs)]
        m = statistics.median(ts)
        print(f"{pages:6} {m:9.3f} {1000 * m / pages:8.2f}")


if __name__ == "__main__":
    main()

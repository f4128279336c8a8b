#!/usr/bin/python3
"""A CT-like phantom in Hounsfield units, for the README's bone-window image.

Writes an int16 NIfTI-1 file whose stored values are HU + 1024 with scl_inter
-1024 (as scanners' DICOM rescale intercepts give them): air, a body of soft
tissue (40 HU) under a fat layer (-100 HU), two lungs (-850 HU), a spine of
vertebrae (cortical rim 1200 HU, marrow 300 HU) and ribs (900 HU). RAS+, 1 mm.

    docs/ct_phantom.py OUT.nii.gz [--size 160]
"""
import argparse

import nibabel as nib
import numpy as np


def phantom(n):
    z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float32)
    c = (n - 1) / 2.0
    u, v, w = (x - c) / (0.42 * n), (y - c) / (0.30 * n), (z - c) / (0.48 * n)
    hu = np.full((n, n, n), -1000.0, np.float32)
    body = u * u + v * v < 1.0
    body &= np.abs(w) < 1.0
    hu[body] = -100.0  # fat
    inner = (u / 0.9) ** 2 + (v / 0.85) ** 2 < 1.0
    hu[body & inner] = 40.0  # soft tissue
    for side in (-1.0, 1.0):
        lung = ((u - 0.45 * side) / 0.33) ** 2 + ((v + 0.05) / 0.55) ** 2 + (w / 0.8) ** 2 < 1.0
        hu[lung] = -850.0
    # The spine: a column of vertebrae behind the centre (posterior: -y), with discs.
    r = np.sqrt(((x - c) / (0.08 * n)) ** 2 + ((y - (c - 0.18 * n)) / (0.07 * n)) ** 2)
    vertebra = (r < 1.0) & (np.mod(z, 0.1 * n) > 0.015 * n) & body
    hu[vertebra] = 300.0
    hu[vertebra & (r > 0.75)] = 1200.0
    # Ribs: hoops around the body in planes of constant z.
    hoop = np.abs(np.sqrt(u * u + (v / 1.05) ** 2) - 0.86) < 0.035
    rib = hoop & (np.mod(z, 0.09 * n) < 0.03 * n) & (np.abs(w) < 0.7) & (v < 0.6)
    hu[rib] = 900.0
    return np.transpose(np.round(hu + 1024.0).astype(np.int16), (2, 1, 0))  # x fastest


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("output")
    p.add_argument("--size", type=int, default=160)
    a = p.parse_args()
    img = nib.Nifti1Image(phantom(a.size), np.diag([1.0, 1.0, 1.0, 1.0]))
    img.header.set_slope_inter(1.0, -1024.0)
    img.header.set_xyzt_units("mm")
    img.set_sform(img.affine, code=1)
    nib.save(img, a.output)


if __name__ == "__main__":
    main()

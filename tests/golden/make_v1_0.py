#!/usr/bin/env python3
"""Made the format 1.0 golden files ONCE. Do not run again: see README.md.

Usage (from this folder, with the octbuild to use on PATH):
    PATH=/path/to/build/bin:$PATH python3 make_v1_0.py

Writes the two raw volumes below, converts them with octbuild (which refuses to
replace an existing .octv), and removes the raw files. The formulas are repeated in
tests/format/golden_test.cpp, which checks every voxel against them.
"""
import math
import os
import struct
import subprocess


def uint8_value(x, y, z):
    if x < 8 and y < 8 and z < 8:
        return 0  # brick (0,0,0): all background, a fill brick
    if x >= 8 and y >= 8 and z >= 8:
        return 77  # brick (1,1,1): one value, a constant brick
    return (x * 7 + y * 3 + z * 5) % 200


def float32_value(x, y, z):
    if (x, y, z) in ((1, 2, 3), (8, 7, 9)):
        return math.nan  # stored as the quiet NaN 0x7FC00000
    return (x * 4 - y * 3 + z * 2) * 0.125


def write_raw(path, dims, fmt, value):
    nx, ny, nz = dims
    with open(path, "wb") as f:
        for z in range(nz):
            for y in range(ny):
                for x in range(nx):
                    v = value(x, y, z)
                    if fmt == "<f" and math.isnan(v):
                        f.write(struct.pack("<I", 0x7FC00000))
                    else:
                        f.write(struct.pack(fmt, v))


def main():
    write_raw("v1_0_uint8.raw", (13, 11, 9), "<B", uint8_value)
    subprocess.run(["octbuild", "v1_0_uint8.raw", "--dims", "13,11,9", "--type", "uint8",
                    "--spacing", "0.5,0.75,2", "--brick", "8",
                    "--range", "mid=40:100", "--range", "120:160", "--range", "c=77:77",
                    "-o", "v1_0_uint8.octv"], check=True)
    write_raw("v1_0_float32.raw", (9, 8, 10), "<f", float32_value)
    subprocess.run(["octbuild", "v1_0_float32.raw", "--dims", "9,8,10", "--type", "float32",
                    "--brick", "8", "--nan", "empty", "--range", "pos=0.5:100",
                    "-o", "v1_0_float32.octv"], check=True)
    os.remove("v1_0_uint8.raw")
    os.remove("v1_0_float32.raw")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Made the format 1.3 golden file ONCE. Do not run again: see README.md.

Usage (from this folder, with the octbuild to use on PATH):
    PATH=/path/to/build/bin:$PATH python3 make_v1_3.py

The same uint8 volume and flags as v1_0_uint8.octv (the formulas come from
make_v1_0.py), written by the format 1.3 writer: its header adds the level table
(1.2; --levels auto gives one coarser level here) and the world extension (1.3), and
it has no value extension (1.4). tests/format/golden_test.cpp checks it.
"""
import os
import subprocess

from make_v1_0 import uint8_value, write_raw


def main():
    write_raw("v1_3_uint8.raw", (13, 11, 9), "<B", uint8_value)
    subprocess.run(["octbuild", "v1_3_uint8.raw", "--dims", "13,11,9", "--type", "uint8",
                    "--spacing", "0.5,0.75,2", "--brick", "8",
                    "--range", "mid=40:100", "--range", "120:160", "--range", "c=77:77",
                    "--no-xdmf", "-o", "v1_3_uint8.octv"], check=True)
    os.remove("v1_3_uint8.raw")


if __name__ == "__main__":
    main()

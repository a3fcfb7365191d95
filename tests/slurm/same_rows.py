"""Compare two campaign results directories row for row: the same run ids, each once, and every
value equal (floats bit for bit), the wall-time columns aside. Exit status 1 on a difference.

Usage: python3 tests/slurm/same_rows.py DIR_A DIR_B
"""

import glob
import math
import os
import struct
import sys

import pyarrow.parquet as pq

WALL = {"run_wall_s", "replan_wall_s", "replan_each_wall_s", "replan_max_wall_s"}


def rows(root):
    parts = sorted(glob.glob(os.path.join(root, "part-*.parquet")))
    if not parts:
        sys.exit(f"{root}: no part files")
    out = {}
    for p in parts:
        for r in pq.read_table(p).to_pylist():
            rid = r["run_id"]
            if rid in out:
                sys.exit(f"{root}: run {rid} appears twice")
            out[rid] = {
                k: (struct.pack("<d", v) if isinstance(v, float) else v)
                for k, v in r.items()
                if k not in WALL
            }
    return out


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: same_rows.py DIR_A DIR_B")
    a, b = rows(sys.argv[1]), rows(sys.argv[2])
    if sorted(a) != sorted(b):
        sys.exit(f"run ids differ: {sorted(set(a) ^ set(b))}")
    for rid in sorted(a):
        if a[rid] != b[rid]:
            diff = [k for k in a[rid] if a[rid][k] != b[rid].get(k)]
            sys.exit(f"run {rid} differs in {diff}")
    print(f"same_rows: {len(a)} runs, identical (wall times aside)")


if __name__ == "__main__":
    main()

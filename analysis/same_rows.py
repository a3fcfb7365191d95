#!/usr/bin/env python3
"""Whether two campaign result directories hold the same rows, bit for bit.

    python3 analysis/same_rows.py DIR_A DIR_B

Every column but the wall times (`*wall_s`, which measure the machine) must have the same name,
type and values in both, row by row in run_id order; floats are compared by their bit patterns
(so NaN equals NaN and -0.0 differs from 0.0). Exit 0 when identical, 1 (naming the first
differing column and runs) otherwise. analysis/behaviour_kept.sh runs it on the campaigns a
refactoring must not change.
"""
import glob
import os
import sys

import polars as pl


def rows(d):
    files = sorted(glob.glob(os.path.join(d, "part-*.parquet")))
    if not files:
        sys.exit(f"{d}: no part-*.parquet")
    df = pl.concat([pl.read_parquet(f) for f in files], how="vertical").sort("run_id")
    return df.select([c for c in df.columns if not c.endswith("wall_s")])


def float_bits(s):
    import struct

    return [None if v is None else struct.unpack("<Q", struct.pack("<d", v))[0] for v in s.to_list()]


def values(s):
    if s.dtype == pl.Float64 or s.dtype == pl.Float32:
        return float_bits(s.cast(pl.Float64))
    if s.dtype == pl.List(pl.Float64):
        return [None if v is None else float_bits(pl.Series(v, dtype=pl.Float64)) for v in s.to_list()]
    return s.to_list()


def main(a, b):
    x, y = rows(a), rows(b)
    if x.columns != y.columns:
        only_a = [c for c in x.columns if c not in y.columns]
        only_b = [c for c in y.columns if c not in x.columns]
        sys.exit(f"columns differ: only in {a}: {only_a}; only in {b}: {only_b}; order {x.columns} vs {y.columns}")
    if x.height != y.height:
        sys.exit(f"{a} has {x.height} rows, {b} {y.height}")
    for c in x.columns:
        if x[c].dtype != y[c].dtype:
            sys.exit(f"column {c}: type {x[c].dtype} in {a}, {y[c].dtype} in {b}")
        va, vb = values(x[c]), values(y[c])
        bad = [i for i in range(len(va)) if va[i] != vb[i]]
        if bad:
            ids = x["run_id"].to_list()
            shown = ", ".join(f"run {ids[i]}: {x[c][i]!r} vs {y[c][i]!r}" for i in bad[:3])
            sys.exit(f"column {c} differs in {len(bad)} of {x.height} rows ({shown})")
    print(f"{a} = {b}: {x.height} rows, {len(x.columns)} columns identical (wall times aside)")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])

"""Open a campaign's results directory with Python polars and pyarrow and check the schema
documented in docs/results.md (schema version 7), and run the docs' polars, pyarrow and DuckDB
one-liners on it, the per-replan list columns' among them. Exit status 1 on any mismatch.

Usage: python3 analysis/check_results.py RESULTS_DIR [--runs N]
"""

import glob
import json
import os
import sys

import polars as pl
import pyarrow.dataset as ds
import pyarrow.parquet as pq

REQUIRED = {
    "run_id": pl.UInt64,
    "seed": pl.UInt64,
    "status": pl.String,
    "success": pl.Boolean,
    "reason": pl.String,
    "failure_applied": pl.Boolean,
    "final_time_s": pl.Float64,
    "final_altitude_error_m": pl.Float64,
    "final_position_error_m": pl.Float64,
    "final_east_error_m": pl.Float64,
    "final_north_error_m": pl.Float64,
    "final_speed_error_mps": pl.Float64,
    "final_flight_path_error_deg": pl.Float64,
    "final_heading_error_deg": pl.Float64,
    "target_miss_m": pl.Float64,
    "max_heat_rate_w_m2": pl.Float64,
    "max_dynamic_pressure_pa": pl.Float64,
    "max_load_factor": pl.Float64,
    "heat_rate_violation_s": pl.Float64,
    "dynamic_pressure_violation_s": pl.Float64,
    "load_factor_violation_s": pl.Float64,
    "heat_rate_excess_pct": pl.Float64,
    "dynamic_pressure_excess_pct": pl.Float64,
    "load_factor_excess_pct": pl.Float64,
    "path_guard_s": pl.Float64,
    "flow_angle_violation_s": pl.Float64,
    "alpha_min_deg": pl.Float64,
    "alpha_max_deg": pl.Float64,
    "bank_max_abs_deg": pl.Float64,
    "attitude_error_std_deg": pl.Float64,
    "replan_count": pl.Float64,
    "replan_wall_s": pl.Float64,
    "replan_iterations": pl.Float64,
    "replan_status": pl.List(pl.String),
    "replan_path": pl.List(pl.String),
    "replan_each_wall_s": pl.List(pl.Float64),
    "replan_max_wall_s": pl.Float64,
    "replan_start_excess_max_pct": pl.Float64,
    "cl_error_snapshot_pct": pl.Float64,
    "cd_error_snapshot_pct": pl.Float64,
    "run_wall_s": pl.Float64,
}


# docs/results.md's one-liners with DIR for the directory (the docs show results/dispersion).
ONE_LINERS = [
    'pl.read_parquet("DIR/part-*.parquet")',
    'pyarrow.dataset.dataset("DIR", format="parquet", exclude_invalid_files=True)',
    "duckdb.sql(\"SELECT * FROM read_parquet('DIR/part-*.parquet')\")",
]

# docs/results.md's per-replan one-liners (list columns, one row per replan), with DIR.
LIST_ONE_LINERS = {
    "polars": 'pl.read_parquet("DIR/part-*.parquet").select(pl.col("replan_each_wall_s").explode().drop_nulls())',
    "pyarrow": 'pyarrow.compute.list_flatten(pyarrow.dataset.dataset("DIR", format="parquet", exclude_invalid_files=True).to_table()["replan_each_wall_s"])',
    "duckdb": "duckdb.sql(\"SELECT unnest(replan_each_wall_s) AS wall_s FROM read_parquet('DIR/part-*.parquet')\")",
}


def fail(msg):
    print(f"check_results: {msg}", file=sys.stderr)
    sys.exit(1)


def main():
    args = sys.argv[1:]
    if not args:
        fail("usage: check_results.py RESULTS_DIR [--runs N]")
    root = args[0]
    runs = int(args[args.index("--runs") + 1]) if "--runs" in args else None
    parts = sorted(glob.glob(os.path.join(root, "part-*.parquet")))
    if not parts:
        fail(f"no part files in {root}")
    df = pl.read_parquet(parts).sort("run_id")
    for name, dtype in REQUIRED.items():
        if name not in df.columns:
            fail(f"missing column {name}")
        if df.schema[name] != dtype:
            fail(f"column {name} is {df.schema[name]}, expected {dtype}")
    if df["run_id"].n_unique() != df.height:
        fail("duplicate run ids")
    if runs is not None and df["run_id"].to_list() != list(range(runs)):
        fail(f"expected run ids 0..{runs - 1}, got {df['run_id'].to_list()}")
    bad = set(df["status"].unique().to_list()) - {"ok", "failed", "error"}
    if bad:
        fail(f"unexpected statuses {bad}")
    if df.filter(pl.col("success") & (pl.col("status") != "ok")).height:
        fail("a success that is not ok")
    # The one-liners of docs/results.md, verbatim, on the directory itself (manifests and the
    # lock file beside the parts): polars, pyarrow and DuckDB see the same rows.
    with open(os.path.join(os.path.dirname(__file__), "..", "docs", "results.md")) as f:
        doc = f.read()
    for line in ONE_LINERS:
        if line.replace("DIR", "results/dispersion") not in doc:
            fail(f"docs/results.md no longer shows `{line}`")
    import duckdb

    counts = {
        "polars": pl.read_parquet(f"{root}/part-*.parquet").height,
        "pyarrow": ds.dataset(root, format="parquet", exclude_invalid_files=True).to_table().num_rows,
        "duckdb": len(duckdb.sql(f"SELECT * FROM read_parquet('{root}/part-*.parquet')").fetchall()),
    }
    if set(counts.values()) != {df.height}:
        fail(f"the readers disagree on the row count: {counts}, expected {df.height}")
    # The per-replan lists: each run's lists as long as its replan count, and the three
    # readers' one-liners of docs/results.md give one row per replan.
    for line in LIST_ONE_LINERS.values():
        if line.replace("DIR", "results/dispersion") not in doc:
            fail(f"docs/results.md no longer shows `{line}`")
    replans = int(df["replan_count"].sum())
    for col in ["replan_status", "replan_path", "replan_each_wall_s"]:
        lengths = df[col].list.len().to_list()
        if lengths != [int(c) for c in df["replan_count"].to_list()]:
            fail(f"{col}: list lengths {lengths} differ from replan_count")
    import pyarrow
    import pyarrow.compute  # noqa: F401 (the one-liner names it)
    import pyarrow.dataset  # noqa: F401

    names = {"pl": pl, "pyarrow": pyarrow, "duckdb": duckdb}
    run = {name: eval(line.replace("DIR", root), names) for name, line in LIST_ONE_LINERS.items()}
    flat = {
        "polars": run["polars"].height,
        "pyarrow": len(run["pyarrow"]),
        "duckdb": len(run["duckdb"].fetchall()),
    }
    if set(flat.values()) != {replans}:
        fail(f"the per-replan one-liners disagree: {flat}, expected {replans} replans")
    # The key-value metadata of docs/results.md, in the footer and in the Arrow schema.
    keys = [b"campaign", b"campaign_hash", b"schema_version", b"reentry_version", b"master_seed"]
    for where, meta in [
        ("footer", pq.read_metadata(parts[0]).metadata),
        ("Arrow schema", pq.read_table(parts[0]).schema.metadata),
    ]:
        for key in keys:
            if not meta or key not in meta:
                fail(f"metadata key {key.decode()} missing from the {where}")
        if meta[b"schema_version"] != b"7":
            fail(f"schema version {meta[b'schema_version']!r} in the {where}")
    manifests = glob.glob(os.path.join(root, "manifest-*.json"))
    if not manifests:
        fail("no manifest")
    for m in manifests:
        with open(m) as f:
            json.load(f)
    rate = df["success"].mean()
    print(
        f"{root}: {df.height} runs, {replans} replans, {len(df.columns)} columns, success rate {rate:.3f}, "
        f"statuses {dict(df.group_by('status').len().iter_rows())}"
    )


if __name__ == "__main__":
    main()

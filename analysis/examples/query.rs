//! Query a campaign's results with Rust polars (docs/analysis.md): scan every part file of
//! every shard, list the runs that did not succeed, worst first, and the success rate in bins
//! of a dispersed quantity.
//!
//! Usage: cargo run --release -p reentry-analysis --example query -- results/ci_coefficient_error

use polars::prelude::*;

/// The runs that did not succeed (worst position error first) and, per bin of `eta_d0`
/// (width 0.02), the runs, the success rate and the median position error.
pub fn query(dir: &str) -> PolarsResult<(DataFrame, DataFrame)> {
    let parts = format!("{dir}/part-*.parquet");
    let runs = LazyFrame::scan_parquet(parts.as_str().into(), ScanArgsParquet::default())?;
    let misses = runs
        .clone()
        .filter(col("success").not())
        .select([
            col("run_id"),
            col("status"),
            col("reason"),
            col("final_position_error_m"),
        ])
        .sort(
            ["final_position_error_m"],
            SortMultipleOptions::default()
                .with_order_descending(true)
                .with_nulls_last(true),
        )
        .collect()?;
    let by_drag = runs
        // A factor is positive, so the integer cast (truncation) is the floor.
        .with_column(
            ((col("eta_d0") * lit(50.0))
                .cast(DataType::Int64)
                .cast(DataType::Float64)
                / lit(50.0))
            .alias("eta_d0_bin"),
        )
        .group_by([col("eta_d0_bin")])
        .agg([
            len().alias("runs"),
            col("success")
                .cast(DataType::Float64)
                .mean()
                .alias("success_rate"),
            col("final_position_error_m")
                .median()
                .alias("median_position_error_m"),
        ])
        .sort(["eta_d0_bin"], SortMultipleOptions::default())
        .collect()?;
    Ok((misses, by_drag))
}

fn main() -> PolarsResult<()> {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "results/ci_coefficient_error".into());
    let (misses, by_drag) = query(&dir)?;
    println!("{misses}\n{by_drag}");
    Ok(())
}

//! The Rust polars snippet of docs/analysis.md is `examples/query.rs`, verbatim (checked here),
//! and it is run here on a dataset with known answers. The Python snippets are run by
//! `analysis/run_doc_snippets.py` in `.ci/run`.

#[allow(dead_code)]
#[path = "../examples/query.rs"]
mod query;

use polars::prelude::*;

#[test]
fn the_docs_show_the_example_verbatim() {
    let doc = include_str!("../../docs/analysis.md");
    let example = include_str!("../examples/query.rs");
    assert!(
        doc.contains(&format!("```rust\n{example}```")),
        "docs/analysis.md must hold analysis/examples/query.rs verbatim in a ```rust block"
    );
}

#[test]
fn the_rust_snippet_answers_known_questions() {
    let dir = std::env::temp_dir().join(format!("reentry-doc-snippets-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // Two part files, as two shards would write them. Bins of eta_d0 (width 0.02): 0.96 holds
    // runs 0 and 1 (one success), 1.00 runs 2, 3, 4 (two), 1.04 run 5 (none).
    let parts = [
        df!(
            "run_id" => [0u64, 1, 2],
            "status" => ["ok", "failed", "ok"],
            "reason" => [None, Some("left the envelope: altitude"), None],
            "success" => [true, false, true],
            "eta_d0" => [0.965, 0.975, 1.001],
            "final_position_error_m" => [120.0, 9.0e5, 80.0],
        )
        .unwrap(),
        df!(
            "run_id" => [3u64, 4, 5],
            "status" => ["ok", "ok", "ok"],
            "reason" => [None, Some("position error 2500.0 m"), Some("position error 1800.0 m")],
            "success" => [true, false, false],
            "eta_d0" => [1.012, 1.019, 1.05],
            "final_position_error_m" => [300.0, 2500.0, 1800.0],
        )
        .unwrap(),
    ];
    for (k, mut df) in parts.into_iter().enumerate() {
        let f = std::fs::File::create(dir.join(format!("part-{k}-of-2-00000.parquet"))).unwrap();
        ParquetWriter::new(f).finish(&mut df).unwrap();
    }
    let (misses, by_drag) = query::query(dir.to_str().unwrap()).unwrap();
    let ids: Vec<u64> = misses
        .column("run_id")
        .unwrap()
        .u64()
        .unwrap()
        .iter()
        .flatten()
        .collect();
    assert_eq!(ids, vec![1, 4, 5], "misses, worst first");
    let f64s = |name: &str| -> Vec<f64> {
        by_drag
            .column(name)
            .unwrap()
            .as_materialized_series()
            .cast(&DataType::Float64)
            .unwrap()
            .f64()
            .unwrap()
            .iter()
            .flatten()
            .collect()
    };
    assert_eq!(f64s("eta_d0_bin"), vec![0.96, 1.0, 1.04]);
    assert_eq!(f64s("runs"), vec![2.0, 3.0, 1.0]);
    let rate = f64s("success_rate");
    for (r, want) in rate.iter().zip([0.5, 2.0 / 3.0, 0.0]) {
        assert!((r - want).abs() < 1e-12, "{rate:?}");
    }
    assert_eq!(
        f64s("median_position_error_m"),
        vec![0.5 * (120.0 + 9.0e5), 300.0, 1800.0]
    );
}

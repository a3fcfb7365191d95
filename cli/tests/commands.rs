//! The small commands through the binary: `simulate` (open loop, a bad vehicle file) and
//! `estimate` (the UKF history in Parquet).

use std::process::Command;

#[test]
fn the_cli_reports_a_bad_vehicle_in_one_sentence_and_fails() {
    let dir = std::env::temp_dir().join(format!("reentry-vehicle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad_vehicle.toml");
    std::fs::write(&path, "[limits]\nalpha_min_deg = 40.0\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_reentry"))
        .args(["simulate", "--vehicle"])
        .arg(&path)
        .output()
        .expect("run reentry");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("bad_vehicle.toml, line 2, key `limits.alpha_min_deg`"),
        "{stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_cli_flies_the_open_loop_example() {
    let out = Command::new(env!("CARGO_BIN_EXE_reentry"))
        .args(["simulate", "--alpha-deg", "15", "--bank-deg", "0"])
        .output()
        .expect("run reentry");
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("reached 24000 m after"), "{stdout}");
    // On the equator heading east nothing turns the vehicle off the equator.
    assert!(
        stdout.contains("final latitude") && stdout.contains(" 0.0000 deg"),
        "{stdout}"
    );
}

#[test]
fn the_estimate_command_writes_the_history_to_parquet() {
    use arrow::array::{Array, Float64Array};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let dir = std::env::temp_dir().join(format!("reentry-estimate-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_reentry"))
        .args(["estimate", "--seed", "3", "--duration-s", "20", "--out"])
        .arg(&dir)
        .output()
        .expect("run reentry");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let file = std::fs::File::open(dir.join("estimate.parquet")).expect("written");
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    let kv = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .cloned()
        .unwrap_or_default();
    assert!(
        kv.iter()
            .any(|k| k.key == "seed" && k.value.as_deref() == Some("3"))
    );
    let mut rows = 0;
    let mut last_t = 0.0;
    for batch in builder.build().unwrap() {
        let batch = batch.unwrap();
        rows += batch.num_rows();
        let t = batch
            .column_by_name("t_s")
            .unwrap()
            .as_any()
            .downcast_ref::<Float64Array>()
            .unwrap();
        last_t = t.value(t.len() - 1);
        assert!(batch.column_by_name("cl_error_pct").is_some());
    }
    assert_eq!(rows, 200);
    assert!((last_t - 20.0).abs() < 1e-9);
    std::fs::remove_dir_all(&dir).ok();
}

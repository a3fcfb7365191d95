//! `reentry fly` through the binary: outputs, and input errors caught before any work.

mod common;

use std::process::Command;

fn tmp(name: &str) -> common::Scratch {
    common::Scratch::new("fly", name, true)
}

#[test]
fn fly_writes_summary_history_and_figures() {
    let dir = tmp("ok");
    // A coarser offline mesh than the paper's keeps the test short.
    let mission = dir.join("mission.toml");
    std::fs::write(&mission, "[planner]\nsegments = 12\nnodes = 96\n").unwrap();
    let out_dir = dir.join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_reentry"))
        .args(["fly", "--scenario", "normal", "--seed", "3", "--mission"])
        .arg(&mission)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("normal: completed"), "{stdout}");
    for f in [
        "summary.parquet",
        "history.parquet",
        "replans.parquet",
        "reference.parquet",
    ] {
        let bytes = std::fs::read(out_dir.join(f)).unwrap();
        assert_eq!(&bytes[..4], b"PAR1", "{f}");
    }
    // Sizes from plot::draw_panels: 700 px per column, 320 px per row plus a 40 px title;
    // errors.png is 2×2 panels, attitude.png 1×2, path.png 2×2 at 1400×720.
    for (f, w, h) in [
        ("errors.png", 1400, 680),
        ("attitude.png", 700, 680),
        ("path.png", 1400, 720),
    ] {
        let bytes = std::fs::read(out_dir.join(f)).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{f}");
        assert!(bytes.len() > 20_000, "{f}: {} bytes", bytes.len());
        let be =
            |k: usize| u32::from_be_bytes([bytes[k], bytes[k + 1], bytes[k + 2], bytes[k + 3]]);
        assert_eq!((be(16), be(20)), (w, h), "{f}: IHDR size");
    }
    // The summary row holds the terminal errors; they are small in the normal case.
    let file = std::fs::File::open(out_dir.join("summary.parquet")).unwrap();
    let mut reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap();
    let batch = reader.next().unwrap().unwrap();
    assert_eq!(batch.num_rows(), 1);
    let get = |name: &str| {
        batch
            .column_by_name(name)
            .unwrap_or_else(|| panic!("no column {name}"))
            .as_any()
            .downcast_ref::<arrow::array::Float64Array>()
            .unwrap()
            .value(0)
    };
    assert!(get("final_altitude_error_m").abs() < 120.0);
    assert!(get("final_position_error_m") < 120.0);
    assert!(get("final_speed_error_mps").abs() < 0.4);
    assert!(no_tmp_files(&out_dir));
}

fn no_tmp_files(dir: &std::path::Path) -> bool {
    std::fs::read_dir(dir)
        .unwrap()
        .all(|e| !e.unwrap().file_name().to_string_lossy().ends_with(".tmp"))
}

#[test]
fn a_bad_flight_file_is_refused_with_file_line_and_key_before_any_work() {
    let dir = tmp("bad");
    let cases = [
        (
            "[rates]\ncontrol_hz = 50.0\nguidance_hz = 7.0\n",
            "rates.guidance_hz",
            3,
        ),
        (
            "seed = 1\n[guidance]\nknot_spacing = 1.0\n",
            "knot_spacing",
            3,
        ),
        (
            "[failure]\naxis = 4\nfrom_s = 10.0\neffectiveness = 0.5\n",
            "failure.axis",
            2,
        ),
        ("[truth_eta]\nd0 = -1.0\n", "truth_eta.d0", 2),
    ];
    for (k, (text, key, line)) in cases.iter().enumerate() {
        let cfg = dir.join(format!("flight{k}.toml"));
        std::fs::write(&cfg, text).unwrap();
        let out_dir = dir.join(format!("out{k}"));
        let out = Command::new(env!("CARGO_BIN_EXE_reentry"))
            .arg("fly")
            .arg("--config")
            .arg(&cfg)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&format!("flight{k}.toml")), "{err}");
        assert!(err.contains(key), "{err}");
        assert!(err.contains(&format!("line {line}")), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(!out_dir.exists(), "nothing is written for a refused file");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_reentry"))
        .args(["fly", "--scenario", "sunny-day", "--out"])
        .arg(dir.join("x"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown scenario `sunny-day`"));
}

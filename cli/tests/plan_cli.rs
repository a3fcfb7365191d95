//! `reentry plan` through the binary: outputs and input errors.

use std::process::Command;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("reentry-plan-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn plan_writes_reference_and_summary() {
    let dir = tmp("ok");
    // A coarser mesh than the paper's keeps the test short; the physics is the same.
    let mission = dir.join("mission.toml");
    std::fs::write(&mission, "[planner]\nsegments = 12\nnodes = 96\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_reentry"))
        .arg("plan")
        .arg(&mission)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/plan.json")).unwrap()).unwrap();
    for key in [
        "status",
        "iterations",
        "solve_wall_s",
        "nodes",
        "segments",
        "final_time_s",
        "final_lat_deg",
        "final_lon_deg",
        "final_altitude_m",
        "final_speed_mps",
        "final_gamma_deg",
        "max_heat_rate_w_m2",
        "max_dynamic_pressure_pa",
        "max_load_factor",
    ] {
        assert!(json.get(key).is_some(), "plan.json lacks {key}");
    }
    assert_eq!(json["status"], "converged");
    assert_eq!(json["nodes"], 96);
    assert!((json["final_altitude_m"].as_f64().unwrap() - 24_000.0).abs() < 1.0);
    assert!((json["final_speed_mps"].as_f64().unwrap() - 760.0).abs() < 0.01);
    let lat = json["final_lat_deg"].as_f64().unwrap();
    assert!((lat - 45.1).abs() < 1.5, "{lat}");
    assert!(json["max_heat_rate_w_m2"].as_f64().unwrap() <= 2.0e6 * (1.0 + 1e-6));
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let f = std::fs::File::open(dir.join("out/reference.parquet")).unwrap();
    let r = SerializedFileReader::new(f).unwrap();
    // 96 collocation points + 13 segment boundaries.
    assert_eq!(r.metadata().file_metadata().num_rows(), 109);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_bad_mission_names_line_and_key() {
    let dir = tmp("bad");
    for (text, needle) in [
        (
            "[terminal]\nspeed_mps = -1.0\n",
            "line 2, key `terminal.speed_mps`",
        ),
        ("[planner]\nsegmnts = 3\n", "key `planner.segmnts`"),
        (
            "[vehicle]\nmass_kg = \"heavy\"\n",
            "line 2, key `vehicle.mass_kg`",
        ),
        (
            "[cost]\nkind = \"target_miss\"\naltitude_m = 3e4\nlongitude_deg = 50.0\nlatitude_deg = 95.0\n",
            "key `cost.latitude_deg`",
        ),
    ] {
        let mission = dir.join("m.toml");
        std::fs::write(&mission, text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_reentry"))
            .arg("plan")
            .arg(&mission)
            .arg("--out")
            .arg(dir.join("never"))
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{text}: {err}");
        assert!(!dir.join("never").exists());
    }
    std::fs::remove_dir_all(&dir).ok();
}

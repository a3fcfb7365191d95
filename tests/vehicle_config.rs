//! Vehicle TOML files: overrides, and errors that name the field (and its line).

use reentry::vehicle::Vehicle;
use std::process::Command;

fn err(text: &str) -> reentry::config::ConfigError {
    Vehicle::from_toml("bad.toml", text).expect_err("must be rejected")
}

#[test]
fn overrides_keep_the_other_defaults() {
    let v = Vehicle::from_toml(
        "v.toml",
        "mass_kg = 1000.0\n[limits]\nalpha_max_deg = 30.0\n",
    )
    .expect("valid");
    assert_eq!(v.mass_kg, 1000.0);
    assert_eq!(v.limits.alpha_max_deg, 30.0);
    assert_eq!(v.limits.alpha_min_deg, -5.0);
    assert_eq!(v.s_ref_m2, 0.4839);
}

#[test]
fn negative_mass_names_field_and_line() {
    let e = err("s_ref_m2 = 0.5\nmass_kg = -3.0\n");
    assert_eq!(e.key.as_deref(), Some("mass_kg"));
    assert_eq!(e.line, Some(2));
    let msg = e.to_string();
    assert!(
        msg.contains("bad.toml") && msg.contains("line 2") && msg.contains("mass_kg"),
        "{msg}"
    );
}

#[test]
fn unknown_field_is_named() {
    let e = err("[aero]\ncl0 = -0.2\nclz = 1.0\n");
    assert!(e.message.contains("clz"), "{e}");
    assert_eq!(e.line, Some(3), "{e}");
}

#[test]
fn unordered_alpha_limits_are_named() {
    let e = err("[limits]\nalpha_min_deg = 40.0\nalpha_max_deg = 35.0\n");
    assert_eq!(e.key.as_deref(), Some("limits.alpha_min_deg"), "{e}");
    assert_eq!(e.line, Some(2));
}

#[test]
fn string_for_a_number_is_named() {
    let e = err("mass_kg = 907.2\n\n[atmosphere]\nscale_height_m = \"seven km\"\n");
    assert_eq!(e.key.as_deref(), Some("atmosphere.scale_height_m"), "{e}");
    assert_eq!(e.line, Some(4));
}

#[test]
fn non_finite_and_bad_array_entries_are_named() {
    let e = err("[limits]\nheat_rate_max_w_m2 = nan\n");
    assert_eq!(e.key.as_deref(), Some("limits.heat_rate_max_w_m2"), "{e}");
    let e = err("[actuator]\neffectiveness_per_rad = [0.01, -0.01, 0.1]\n");
    assert_eq!(
        e.key.as_deref(),
        Some("actuator.effectiveness_per_rad.1"),
        "{e}"
    );
    assert_eq!(e.line, Some(2));
}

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
fn the_bundled_vehicle_file_is_the_default_vehicle() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/vehicle_cavh.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let v = Vehicle::from_toml(path, &text).expect("valid");
    assert_eq!(v, Vehicle::default());
}

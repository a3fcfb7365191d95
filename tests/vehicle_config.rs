//! Vehicle TOML files: overrides, and errors that name the field (and its line).

use reentry::vehicle::Vehicle;

fn err(text: &str) -> reentry::input::ConfigError {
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
fn the_bundled_vehicle_file_is_the_default_vehicle() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/vehicle_cavh.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let v = Vehicle::from_toml(path, &text).expect("valid");
    assert_eq!(v, Vehicle::default());
}

//! The campaigns shipped in campaigns/ parse, and the paper's three are the scenarios the
//! closed-loop tests fly.

use reentry::campaign::Campaign;
use reentry::simulation::PaperScenario;

fn load(name: &str) -> Campaign {
    let path = format!("{}/campaigns/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    Campaign::from_toml(&path, &text).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn shipped_campaigns_parse_and_the_paper_ones_match_the_scenarios() {
    for (file, scenario) in [
        ("paper_normal", PaperScenario::Normal),
        ("paper_coefficient_error", PaperScenario::CoefficientError),
        ("paper_online_replan", PaperScenario::OnlineReplan),
    ] {
        let c = load(file);
        assert_eq!(c.runs, 1);
        assert!(c.dispersions.is_empty() && c.correlated.is_empty());
        let mut flight = c.inputs(0, None).flight;
        // The campaign derives the noise seed and drops the history; the rest is the preset.
        let mut preset = scenario.config();
        preset.seed = flight.seed;
        preset.history_hz = 0.0;
        flight.vehicle = preset.vehicle;
        assert_eq!(flight, preset, "{file}");
    }
    let d = load("dispersion");
    assert_eq!(d.runs, 1000);
    assert!(d.dispersions.len() >= 15);
    assert!(d.flight.replan.scheduled.is_some());
    // Failures in 10 % of the runs: with Latin hypercube strata of width 1/1000, u < 0.1 holds
    // in exactly the 100 lowest strata.
    let strata = d.strata();
    let with_failure = (0..d.runs)
        .filter(|&r| d.inputs(r, strata.as_ref()).flight.failure.is_some())
        .count();
    assert!((80..=120).contains(&with_failure), "{with_failure}");
    assert_eq!(with_failure, 100);
    let ci = load("ci_coefficient_error");
    assert!(ci.runs <= 16);
}

/// Planner settings of the mission and of the replan are range-checked before anything is
/// planned, and the error names the dotted key and its line.
#[test]
fn planner_settings_out_of_range_are_named() {
    let base = "name = \"x\"\nruns = 1\nseed = 1\n";
    for (table, key, value) in [
        ("mission.planner", "nodes", "100000000"),
        ("mission.planner", "cost_tolerance", "nan"),
        ("mission.planner", "heat_rate_margin", "0.9"),
        ("flight.replan.planner", "recovery_s", "-1.0"),
        ("flight.replan.planner", "recovery_weight", "0.0"),
        ("flight.replan.planner", "time_limit_s", "0.0"),
        ("flight.replan.planner", "stall_after", "1"),
        ("flight.replan.planner", "segments", "0"),
        ("flight.replan.planner", "virtual_control_cap", "10.0"),
        ("flight.replan.planner", "miss_tolerance_m", "-1.0"),
    ] {
        let text = format!("{base}[{table}]\n{key} = {value}\n");
        let e = Campaign::from_toml("c.toml", &text).expect_err(&text);
        assert_eq!(
            e.key.as_deref(),
            Some(format!("{table}.{key}").as_str()),
            "{e}"
        );
        assert_eq!(e.line, Some(5), "{e}");
    }
    // In range, they are taken.
    let text = format!(
        "{base}[mission.planner]\nheat_rate_margin = 0.05\n[flight.replan.planner]\nrecovery_s = 30.0\n"
    );
    let c = Campaign::from_toml("c.toml", &text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.mission.planner.heat_rate_margin, 0.05);
    assert_eq!(c.flight.replan.planner.recovery_s, 30.0);
}

/// The energy reserve's two numbers are range-checked with their dotted keys and line; both
/// are required.
#[test]
fn an_energy_reserve_out_of_range_is_named() {
    let base = "name = \"x\"\nruns = 1\nseed = 1\n[flight.replan.energy_reserve]\n";
    for (speed, release, key) in [
        ("600.0", "2500.0", "speed_mps"),
        ("-1.0", "2500.0", "speed_mps"),
        ("nan", "2500.0", "speed_mps"),
        ("40.0", "100.0", "release_below_mps"),
        ("40.0", "inf", "release_below_mps"),
    ] {
        let text = format!("{base}speed_mps = {speed}\nrelease_below_mps = {release}\n");
        let e = Campaign::from_toml("c.toml", &text).expect_err(&text);
        assert_eq!(
            e.key.as_deref(),
            Some(format!("flight.replan.energy_reserve.{key}").as_str()),
            "{e}"
        );
    }
    assert!(Campaign::from_toml("c.toml", &format!("{base}speed_mps = 40.0\n")).is_err());
    let c = Campaign::from_toml(
        "c.toml",
        &format!("{base}speed_mps = 40.0\nrelease_below_mps = 2500.0\n"),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let r = c.flight.replan.energy_reserve.expect("the reserve");
    assert_eq!((r.speed_mps, r.release_below_mps), (40.0, 2500.0));
}

/// A replan fallback out of range, or one that would aim below the planner's 10 km floor, is
/// refused with the key named.
#[test]
fn a_replan_fallback_out_of_range_is_named() {
    let base = "name = \"x\"\nruns = 1\nseed = 1\n[flight.replan.fallback]\n";
    for (first, max, key) in [
        ("50.0", "8000.0", "first_drop_m"),
        ("nan", "8000.0", "first_drop_m"),
        ("1000.0", "500.0", "max_drop_m"),
        // The default target is at 30 km: 20 km is the deepest drop.
        ("1000.0", "25000.0", "max_drop_m"),
        ("1000.0", "inf", "max_drop_m"),
    ] {
        let text = format!("{base}first_drop_m = {first}\nmax_drop_m = {max}\n");
        let e = Campaign::from_toml("c.toml", &text).expect_err(&text);
        assert_eq!(
            e.key.as_deref(),
            Some(format!("flight.replan.fallback.{key}").as_str()),
            "{e}"
        );
    }
    let low = "[flight.replan.target]\naltitude_m = 10050.0\n";
    let text = format!("{base}first_drop_m = 1000.0\nmax_drop_m = 8000.0\n{low}");
    let e = Campaign::from_toml("c.toml", &text).expect_err(&text);
    assert_eq!(
        e.key.as_deref(),
        Some("flight.replan.fallback.max_drop_m"),
        "{e}"
    );
    let c = Campaign::from_toml(
        "c.toml",
        &format!("{base}first_drop_m = 1000.0\nmax_drop_m = 8000.0\n"),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let f = c.flight.replan.fallback.expect("the fallback");
    assert_eq!((f.first_drop_m, f.max_drop_m), (1000.0, 8000.0));
}

/// A replan planner table that sets one key keeps the online values of the others.
#[test]
fn a_partial_replan_planner_table_keeps_the_online_settings() {
    use reentry::trajectory::planner::PlannerSettings;
    let text = "name = \"x\"\nruns = 1\nseed = 1\n[flight.replan.planner]\nrecovery_s = 30.0\n";
    let c = Campaign::from_toml("c.toml", text).unwrap_or_else(|e| panic!("{e}"));
    let expected = PlannerSettings {
        recovery_s: 30.0,
        ..PlannerSettings::online()
    };
    assert_eq!(c.flight.replan.planner, expected);
    let bad = "name = \"x\"\nruns = 1\nseed = 1\n[flight.replan.planner]\nno_such_key = 1\n";
    let e = Campaign::from_toml("c.toml", bad).expect_err("an unknown key");
    assert!(e.to_string().contains("no_such_key"), "{e}");
}

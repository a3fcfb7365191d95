//! Every number of a flight has a bound, enforced before anything runs and printed in
//! docs/campaigns.md: a corpus of settings just outside their bounds (the hostile inputs that
//! used to be accepted among them), the docs' table against the enforced one, and a property
//! test over mutated campaign files.

use proptest::prelude::*;
use reentry::campaign::Campaign;
use reentry::input::Bound;
use reentry::simulation::{FLIGHT_BOUNDS, FlightConfig};

const BASE: &str = "name = \"b\"\nruns = 3\nseed = 1\n";

/// Every table of bounds a flight's validation enforces, with its key prefix under `[flight]`.
fn tables() -> Vec<(&'static str, &'static [Bound])> {
    vec![
        ("", FLIGHT_BOUNDS),
        ("estimator.", reentry::estimation::EstimatorSettings::BOUNDS),
        ("guidance.weights.", reentry::guidance::LqrWeights::BOUNDS),
        (
            "guidance.terminal_weights.",
            reentry::guidance::LqrWeights::BOUNDS,
        ),
        (
            "guidance.path_guard.",
            reentry::guidance::PathGuardSettings::BOUNDS,
        ),
        ("control.", reentry::control::SmcGains::BOUNDS),
    ]
}

/// Each bounded value of a validated flight with its key under `[flight]`.
fn bounded_values(f: &FlightConfig) -> Vec<(String, f64)> {
    let g = &f.guidance;
    let mut v: Vec<(String, f64)> = Vec::new();
    for (prefix, values) in [
        ("", f.bounded()),
        ("estimator.", f.estimator.bounded()),
        ("guidance.weights.", g.weights.bounded()),
        ("guidance.terminal_weights.", g.terminal_weights.bounded()),
        ("guidance.path_guard.", g.path_guard.bounded()),
        ("control.", f.control.bounded()),
    ] {
        v.extend(values.into_iter().map(|(k, x)| (format!("{prefix}{k}"), x)));
    }
    v
}

/// The docs' bounds table of the flight: (`flight.KEY`, interval, why) per row.
fn documented() -> Vec<(String, String, String)> {
    let path = format!("{}/docs/campaigns.md", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| l.starts_with("| `flight."))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            (
                cells[1].trim_matches('`').to_string(),
                cells[2].to_string(),
                cells[3].to_string(),
            )
        })
        .collect()
}

fn refused(snippet: &str) -> reentry::input::ConfigError {
    let text = format!("{BASE}{snippet}");
    match Campaign::from_toml("c.toml", &text) {
        Ok(_) => panic!("accepted:\n{snippet}"),
        Err(e) => e,
    }
}

/// The defects of the hardening review and their neighbours: each refused at validation, the
/// error naming the key and its line.
#[test]
fn every_flight_setting_beyond_its_bound_is_named_with_its_line() {
    let cases: &[(&str, &str)] = &[
        (
            "[flight.replan.terminal]\nspeed_mps = nan\n",
            "flight.replan.terminal.speed_mps",
        ),
        (
            "[flight.replan.terminal]\nspeed_mps = -760.0\n",
            "flight.replan.terminal.speed_mps",
        ),
        (
            "[flight.replan.terminal]\nflight_path_deg = 89.0\n",
            "flight.replan.terminal.flight_path_deg",
        ),
        (
            "[flight.replan]\nlimit_margin_deg = 40.0\n",
            "flight.replan.limit_margin_deg",
        ),
        // β's box is ±5°: 4.5° on both sides leaves 1°.
        (
            "[flight.guidance]\nlimit_margin_deg = 4.5\n",
            "flight.guidance.limit_margin_deg",
        ),
        (
            "[flight.guidance]\nlimit_margin_deg = inf\n",
            "flight.guidance.limit_margin_deg",
        ),
        (
            "[flight.replan.scheduled]\nstart_s = -100.0\nswitch_s = -50.0\n",
            "flight.replan.scheduled.start_s",
        ),
        (
            "[flight.replan.scheduled]\nstart_s = 120.0\nswitch_s = inf\n",
            "flight.replan.scheduled.switch_s",
        ),
        (
            "[flight.replan.scheduled]\nstart_s = 120.0\nswitch_s = 900.0\n",
            "flight.replan.scheduled.switch_s",
        ),
        (
            "[flight.replan.scheduled]\nstart_s = 120.0\nswitch_s = 100.0\n",
            "flight.replan.scheduled.switch_s",
        ),
        (
            "[flight.replan.scheduled]\nstart_s = 5000.0\nswitch_s = 5010.0\n",
            "flight.replan.scheduled.start_s",
        ),
        (
            "[flight.rates]\ncontrol_hz = 1e6\n",
            "flight.rates.control_hz",
        ),
        (
            "[flight.rates]\ncontrol_hz = 50.0\nguidance_hz = 7.0\n",
            "flight.rates.guidance_hz",
        ),
        (
            "[flight.replan.event]\nmax_replans = 100000\n",
            "flight.replan.event.max_replans",
        ),
        (
            "[flight.replan.event]\nmin_interval_s = 0.0\n",
            "flight.replan.event.min_interval_s",
        ),
        (
            "[flight.replan.event]\nmin_interval_s = 20.0\nwindow_s = 30.0\n",
            "flight.replan.event.min_interval_s",
        ),
        (
            "[flight.replan.event]\ncheck_interval_s = 0.1\n",
            "flight.replan.event.check_interval_s",
        ),
        (
            "[flight.replan.event]\nthreshold = 1e-12\n",
            "flight.replan.event.threshold",
        ),
        (
            "[flight.replan.event]\nsignificance = -inf\n",
            "flight.replan.event.significance",
        ),
        (
            "[flight.replan.event]\naltitude_error_m = nan\n",
            "flight.replan.event.altitude_error_m",
        ),
        (
            "[flight.replan.planner]\ntime_limit_s = 61.0\n[flight.replan.event]\n",
            "flight.replan.planner.time_limit_s",
        ),
        (
            "[flight]\nestimate_snapshot_s = 1e9\n",
            "flight.estimate_snapshot_s",
        ),
        (
            "[flight]\nestimate_snapshot_s = 4500.0\n",
            "flight.estimate_snapshot_s",
        ),
        ("[flight]\nhistory_hz = 100.0\n", "flight.history_hz"),
        (
            "[flight]\ntruth_density_factor = 1e300\n",
            "flight.truth_density_factor",
        ),
        (
            "[flight.envelope]\naltitude_min_m = 70000.0\naltitude_max_m = 150000.0\n",
            "flight.envelope.altitude_max_m",
        ),
        (
            "[flight.envelope]\nspeed_min_mps = 7000.0\n",
            "flight.envelope.speed_min_mps",
        ),
        (
            "[flight.envelope]\naltitude_max_m = -inf\n",
            "flight.envelope.altitude_max_m",
        ),
        (
            "[flight.initial_offset]\naltitude_m = 1e300\n",
            "flight.initial_offset.altitude_m",
        ),
        (
            "[flight.failure]\naxis = 1\nfrom_s = nan\neffectiveness = 0.5\n",
            "flight.failure.from_s",
        ),
        (
            "[flight.attitude_sensor]\nangle_sigma_deg = -0.1\n",
            "flight.attitude_sensor.angle_sigma_deg",
        ),
        (
            "[flight.estimator]\nnis_gate = inf\n",
            "flight.estimator.nis_gate",
        ),
        (
            "[flight.control]\nk11_per_s = 1e300\n",
            "flight.control.k11_per_s",
        ),
        (
            "[flight.guidance.weights]\nmoment_n_m = [1.0, 0.0, 1.0]\n",
            "flight.guidance.weights.moment_n_m.1",
        ),
        (
            "[flight.guidance]\nknot_spacing_s = 1e-6\n",
            "flight.guidance.knot_spacing_s",
        ),
        (
            "[flight.replan.target]\naltitude_m = 5000.0\n",
            "flight.replan.target.altitude_m",
        ),
    ];
    for (snippet, key) in cases {
        let e = refused(snippet);
        assert_eq!(e.key.as_deref(), Some(*key), "{snippet}: {e}");
        assert!(e.line.is_some(), "{snippet}: no line in {e}");
    }
    // A campaign name long enough to name no directory.
    let long = format!("name = \"{}\"\nruns = 3\nseed = 1\n", "n".repeat(10_000));
    let e = Campaign::from_toml("c.toml", &long).expect_err("a 10 000-character name");
    assert_eq!(e.key.as_deref(), Some("name"));
    assert!(e.to_string().len() < 300, "{e}");
}

/// The settings just inside their bounds are accepted: the bounds refuse what they say and
/// nothing more.
#[test]
fn settings_on_their_bounds_are_accepted() {
    for snippet in [
        "[flight.replan]\nlimit_margin_deg = 10.0\n",
        "[flight.guidance]\nlimit_margin_deg = 4.0\n",
        "[flight.replan.scheduled]\nstart_s = 0.0\nswitch_s = 600.0\n",
        "[flight.rates]\ncontrol_hz = 1000.0\nguidance_hz = 1000.0\n",
        "[flight.replan.event]\nmax_replans = 20\nmin_interval_s = 10.0\ncheck_interval_s = 1.0\nwindow_s = 10.0\n",
        "[flight.replan.event]\naltitude_error_m = inf\n",
        "[flight.replan.planner]\ntime_limit_s = 60.0\n[flight.replan.event]\n",
        "[flight.replan]\niteration_s = 0.0\n[flight.replan.event]\n",
        "[flight]\nestimate_snapshot_s = 4000.0\nhistory_hz = 50.0\n",
        "[flight.envelope]\naltitude_min_m = 0.0\naltitude_max_m = 60000.0\n",
    ] {
        let text = format!("{BASE}{snippet}");
        Campaign::from_toml("c.toml", &text).unwrap_or_else(|e| panic!("{snippet}: {e}"));
    }
}

/// docs/campaigns.md's table of flight bounds is the one validation enforces, row for row.
#[test]
fn the_documented_flight_bounds_are_the_enforced_ones() {
    let mut enforced: Vec<(String, String, String)> = tables()
        .iter()
        .flat_map(|(prefix, t)| {
            t.iter().map(move |b| {
                (
                    format!("flight.{prefix}{}", b.key),
                    b.interval(),
                    b.why.to_string(),
                )
            })
        })
        .collect();
    let mut docs = documented();
    enforced.sort();
    docs.sort();
    let table: String = enforced
        .iter()
        .map(|(k, i, w)| format!("| `{k}` | {i} | {w} |\n"))
        .collect();
    assert_eq!(docs, enforced, "docs/campaigns.md should list:\n{table}");
}

/// A value for a mutated key: the hostile kinds (NaN, ±∞, huge, negative, zero, wrong types)
/// and plain numbers of every scale.
fn hostile_value() -> impl Strategy<Value = toml::Value> {
    prop_oneof![
        Just(toml::Value::Float(f64::NAN)),
        Just(toml::Value::Float(f64::INFINITY)),
        Just(toml::Value::Float(f64::NEG_INFINITY)),
        Just(toml::Value::Float(1e300)),
        Just(toml::Value::Float(-1e300)),
        Just(toml::Value::Float(0.0)),
        Just(toml::Value::Float(-1.0)),
        Just(toml::Value::Integer(i64::MAX)),
        Just(toml::Value::Integer(-1)),
        Just(toml::Value::Integer(0)),
        (-1e6f64..1e6).prop_map(toml::Value::Float),
        (-30i32..30).prop_map(|e| toml::Value::Float(10f64.powi(e))),
        (0i64..100_000).prop_map(toml::Value::Integer),
        Just(toml::Value::String("x".into())),
        Just(toml::Value::Boolean(true)),
        Just(toml::Value::Array(vec![toml::Value::Float(1.0)])),
        Just(toml::Value::Table(toml::Table::new())),
    ]
}

/// Set `path` (dotted) in `t` to `v`, making the tables on the way (a key that is not a table
/// on the way is replaced by one).
fn set(t: &mut toml::Table, path: &str, v: toml::Value) {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().unwrap();
    let mut cur = t;
    for p in parts {
        let e = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if !e.is_table() {
            *e = toml::Value::Table(toml::Table::new());
        }
        cur = e.as_table_mut().unwrap();
    }
    cur.insert(last.to_string(), v);
}

/// Every key a mutation may touch: the bounded flight keys (reaching the optional tables too),
/// the top-level and success keys, and a key no table has.
fn mutable_keys() -> Vec<String> {
    let mut keys: Vec<String> = tables()
        .iter()
        .flat_map(|(prefix, t)| t.iter().map(move |b| format!("flight.{prefix}{}", b.key)))
        .map(|k| k.replace("moment_n_m.0", "moment_n_m"))
        .filter(|k| !k.ends_with(".1") && !k.ends_with(".2"))
        .collect();
    keys.extend(
        [
            "runs",
            "seed",
            "name",
            "output.part_runs",
            "success.max_altitude_error_m",
            "success.accepted_excess.heat_rate_pct",
            "mission.planner.final_time_max_s",
            "mission.planner.nodes",
            "flight.replan.planner.time_limit_s",
            "flight.replan.planner.max_iterations",
            "dispersions.eta_d0.sigma",
            "dispersions.initial_altitude_m.sigma",
            "flight.no_such_key",
        ]
        .map(String::from),
    );
    keys
}

fn base_campaign() -> toml::Table {
    let path = format!(
        "{}/campaigns/ci_dispersion.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut t: toml::Table = std::fs::read_to_string(path).unwrap().parse().unwrap();
    // Small enough that validating the strata of every run stays cheap.
    t.insert("runs".into(), toml::Value::Integer(20));
    t
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// Every mutated campaign is refused with an error naming a key, or it validates with every
    /// bounded value inside the documented bound. Nothing panics.
    #[test]
    fn a_mutated_campaign_is_refused_by_key_or_lies_within_its_bounds(
        edits in proptest::collection::vec((0usize..1000, hostile_value()), 1..4),
    ) {
        let keys = mutable_keys();
        let mut t = base_campaign();
        for (k, v) in edits {
            set(&mut t, &keys[k % keys.len()], v);
        }
        let text = toml::to_string(&t).unwrap();
        match Campaign::from_toml("m.toml", &text) {
            Err(e) => prop_assert!(e.key.is_some(), "no key in: {e}\n{text}"),
            Ok(c) => {
                let docs = documented();
                for (key, v) in bounded_values(&c.flight) {
                    let full = format!("flight.{key}");
                    let row = docs.iter().find(|(k, _, _)| *k == full);
                    prop_assert!(row.is_some(), "{full} is not documented");
                    let bound = tables()
                        .iter()
                        .flat_map(|(p, t)| t.iter().map(move |b| (format!("flight.{p}{}", b.key), *b)))
                        .find(|(k, _)| *k == full)
                        .map(|(_, b)| b)
                        .unwrap();
                    prop_assert!(bound.holds(v), "{full} = {v} validated outside {}", bound.interval());
                }
            }
        }
    }
}

/// Every shipped campaign and flight file lies within the bounds.
#[test]
fn every_shipped_campaign_and_flight_file_validates() {
    let dir = format!("{}/campaigns", env!("CARGO_MANIFEST_DIR"));
    let mut checked = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if !name.ends_with(".toml") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        if name.starts_with("flight_") {
            FlightConfig::from_toml(&name, &text).unwrap_or_else(|e| panic!("{e}"));
        } else if name.starts_with("paper_offline") || name.starts_with("vehicle_") {
            continue;
        } else {
            Campaign::from_toml(&name, &text).unwrap_or_else(|e| panic!("{e}"));
        }
        checked += 1;
    }
    assert!(checked >= 8, "{checked}");
}

//! The paper's three closed-loop scenarios (section 4) against its figures: normal
//! conditions, coefficient errors on the offline reference, and coefficient errors with the
//! UKF and online replanning. One offline reference (J_GPM1, 186 nodes) serves all three.

use reentry::simulation::{FlightOutcome, FlightStatus, PaperScenario, fly};
use reentry::trajectory::Status;
use reentry::trajectory::planner::{Plan, PlannerSettings, paper_offline, plan};
use reentry::vehicle::CoeffFactors;
use std::sync::OnceLock;

/// The paper's offline problem planned with the default heating margin (3 %), as the paper's
/// closed-loop campaigns fly it: the path guard needs the reference to leave it room.
fn offline() -> &'static Plan {
    static P: OnceLock<Plan> = OnceLock::new();
    P.get_or_init(|| {
        let (problem, spec, guess, paper) = paper_offline();
        let settings = PlannerSettings {
            heat_rate_margin: PlannerSettings::offline().heat_rate_margin,
            ..paper
        };
        let p = plan(&problem, &spec, &guess, &settings).expect("offline plan");
        assert_eq!(p.reference.status, Status::Converged);
        p
    })
}

/// `campaigns/dispersion.toml` and its offline reference, planned once for the tests that fly
/// its runs.
fn dispersion() -> &'static (reentry::campaign::Campaign, Plan) {
    static D: OnceLock<(reentry::campaign::Campaign, Plan)> = OnceLock::new();
    D.get_or_init(|| {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/dispersion.toml");
        let text = std::fs::read_to_string(path).expect("the shipped campaign");
        let c = reentry::campaign::Campaign::from_toml(path, &text).expect("valid");
        let plan = c
            .mission
            .reference()
            .expect("the campaign's offline reference");
        (c, plan)
    })
}

fn run(s: PaperScenario) -> FlightOutcome {
    let o = fly(&s.config(), &offline().reference, &CoeffFactors::NOMINAL).expect("valid");
    let te = &o.terminal;
    eprintln!(
        "{}: {:?} at {:.1} s: altitude {:.1} m, position {:.1} m, speed {:.3} m/s, \
         flight path {:.4} deg, heading {:.4} deg; attitude error std (deg) {:.5?}; \
         alpha {:.2}..{:.2} deg, |bank| <= {:.2} deg; C_L/C_D error at 100 s {:.3}/{:.3} %; \
         {} replans; wall {:.2} s",
        s.name(),
        o.status,
        o.final_time_s,
        te.altitude_m,
        te.position_m,
        te.speed_mps,
        te.flight_path_deg,
        te.heading_deg,
        o.attitude_error_std_deg,
        o.path.alpha_min_rad.to_degrees(),
        o.path.alpha_max_rad.to_degrees(),
        o.path.bank_max_abs_rad.to_degrees(),
        o.cl_error_snapshot_pct,
        o.cd_error_snapshot_pct,
        o.replans.len(),
        o.wall_s
    );
    for r in &o.replans {
        eprintln!("  replan {r:?}");
    }
    o
}

fn normal() -> &'static FlightOutcome {
    static O: OnceLock<FlightOutcome> = OnceLock::new();
    O.get_or_init(|| run(PaperScenario::Normal))
}

/// Paper section 4.2: height and position errors within 120 m, speed error within 0.4 m/s.
#[test]
fn normal_conditions_meet_the_paper_bounds() {
    let o = normal();
    assert_eq!(o.status, FlightStatus::Completed);
    assert!((o.final_time_s - offline().reference.tf_s).abs() < 1e-6);
    let te = &o.terminal;
    assert!(te.altitude_m.abs() <= 120.0, "{te:?}");
    assert!(te.position_m <= 120.0, "{te:?}");
    assert!(te.speed_mps.abs() <= 0.4, "{te:?}");
    assert!(o.attitude_error_std_max_deg() <= 0.05);
    // Inside every path limit for the whole flight (the paper's Figure 7).
    let limits = PaperScenario::Normal.config().vehicle.limits;
    let excess = o.path.excess_pct(&limits);
    assert!(excess.iter().all(|e| *e <= 0.0), "{excess:?}");
    assert!(o.history.as_ref().is_some_and(|h| h.len() > 2000));
}

/// Paper section 4.3: with C_D +10 % and C_L0 −20 % the offline reference is no longer
/// flyable; the paper reports ≈2700 m height, ≤5500 m position and ≈5 m/s speed errors. Here
/// the errors must grow at least tenfold over the normal case.
/// Every column a flight's tables and a planned reference are written with is its schema
/// constant, in the schema's order (`reentry_schema::flight`).
#[test]
fn a_flights_tables_have_the_schemas_columns() {
    use reentry::campaign::tables::{history_table, replan_table, summary_table};
    use reentry_schema::flight::{history, replans, summary};
    let names = |t: &reentry::results::Table| -> Vec<String> {
        t.columns().iter().map(|(n, _)| n.clone()).collect()
    };
    let schema = |l: &[reentry_schema::run::Column]| -> Vec<String> {
        l.iter().map(|c| c.name.to_string()).collect()
    };
    let o = normal();
    assert_eq!(names(&summary_table(o)), schema(summary::COLUMNS));
    assert_eq!(names(&replan_table(&o.replans)), schema(replans::COLUMNS));
    let h = o.history.as_ref().expect("recorded");
    assert_eq!(names(&history_table(h)), schema(history::COLUMNS));
    let (c, plan) = dispersion();
    let (reference, _) = reentry::trajectory::mission::reference_table(&c.mission, plan);
    assert_eq!(
        names(&reference),
        schema(&reentry_schema::flight::reference::COLUMNS)
    );
}

#[test]
fn coefficient_errors_on_the_offline_reference_grow_tenfold() {
    let n = normal().terminal;
    let o = run(PaperScenario::CoefficientError);
    assert_eq!(o.status, FlightStatus::Completed);
    let e = o.terminal;
    assert!(
        e.altitude_m.abs() >= 10.0 * n.altitude_m.abs(),
        "{e:?} vs {n:?}"
    );
    assert!(e.position_m >= 10.0 * n.position_m, "{e:?} vs {n:?}");
    assert!(
        e.speed_mps.abs() >= 10.0 * n.speed_mps.abs(),
        "{e:?} vs {n:?}"
    );
    // And they are of the paper's order: kilometres and metres per second.
    assert!(
        e.altitude_m.abs() > 500.0 && e.speed_mps.abs() > 1.0,
        "{e:?}"
    );
}

/// Paper section 4.4: UKF in the loop, J_GPM2 replanned to (50° E, 25° N, 30 km) from the
/// state at 120 s and flown from 130 s: height and position errors within 200 m, speed error
/// within 0.5 m/s, AOA within −5…35°, bank within ±89°, attitude error std ≤ 0.05°.
#[test]
fn online_replan_under_coefficient_errors_meets_the_paper_bounds() {
    let o = run(PaperScenario::OnlineReplan);
    assert_eq!(o.status, FlightStatus::Completed);
    let first = &o.replans[0];
    assert!((first.start_s - 120.0).abs() < 1e-6, "{first:?}");
    assert!(
        first.accepted && first.switch_s >= 130.0 - 1e-6,
        "{first:?}"
    );
    assert!(first.wall_s > 0.0 && first.iterations > 0);
    let e = o.terminal;
    assert!(e.altitude_m.abs() <= 200.0, "{e:?}");
    assert!(e.position_m <= 200.0, "{e:?}");
    assert!(e.speed_mps.abs() <= 0.5, "{e:?}");
    let p = &o.path;
    assert!(p.alpha_min_rad.to_degrees() >= -5.0 && p.alpha_max_rad.to_degrees() <= 35.0);
    assert!(p.bank_max_abs_rad.to_degrees() <= 89.0);
    assert_eq!(p.alpha_violation_s + p.bank_violation_s, 0.0);
    // Inside every path limit for the whole flight (the paper's Figure 7).
    let excess = p.excess_pct(&PaperScenario::OnlineReplan.config().vehicle.limits);
    assert!(excess.iter().all(|e| *e <= 0.0), "{excess:?}");
    assert!(
        o.attitude_error_std_max_deg() <= 0.05,
        "{:?}",
        o.attitude_error_std_deg
    );
    // The reference it ends on reaches the target, so by the triangle inequality the final miss
    // is at most the tracking error plus the planned miss.
    let planned = o
        .replans
        .iter()
        .rev()
        .find(|r| r.accepted)
        .unwrap()
        .planned_miss_m;
    let bound = e.altitude_m.abs() + e.position_m + planned;
    assert!(
        o.target_miss_m <= bound + 1.0,
        "{} vs {bound}",
        o.target_miss_m
    );
    assert!(o.target_miss_m < 500.0, "{}", o.target_miss_m);
    // The UKF's C_L and C_D errors at 100 s: the paper reports 0.86 % and 0.75 %.
    assert!(o.cl_error_snapshot_pct.abs() <= 0.86 && o.cd_error_snapshot_pct.abs() <= 0.75);
}

/// The same scenario planned from the state predicted at the switch (`plan_from_switch`): the
/// vehicle meets the new reference at its first point instead of 10 s late on its AOA ramp, so
/// the switch costs no transient. The bank stays within 5° of the offline reference's own
/// extreme (the paper's policy reaches 88°), and the paper's bounds hold.
#[test]
fn planning_from_the_switch_state_removes_the_switch_transient() {
    let mut cfg = PaperScenario::OnlineReplan.config();
    cfg.replan.plan_from_switch = true;
    let o = fly(&cfg, &offline().reference, &CoeffFactors::NOMINAL).expect("valid");
    let e = o.terminal;
    let bank = o.path.bank_max_abs_rad.to_degrees();
    eprintln!(
        "plan from switch: {:?}, altitude {:.1} m, position {:.1} m, speed {:.3} m/s, \
         |bank| <= {bank:.2} deg, attitude error std {:.5?} deg, replans {:?}",
        o.status, e.altitude_m, e.position_m, e.speed_mps, o.attitude_error_std_deg, o.replans
    );
    assert_eq!(o.status, FlightStatus::Completed);
    let first = &o.replans[0];
    assert!(
        (first.start_s - 120.0).abs() < 1e-6 && first.accepted,
        "{first:?}"
    );
    assert!((first.switch_s - 130.0).abs() < 1e-6, "{first:?}");
    assert!(
        e.altitude_m.abs() <= 200.0 && e.position_m <= 200.0,
        "{e:?}"
    );
    assert!(e.speed_mps.abs() <= 0.5, "{e:?}");
    let offline_bank = offline()
        .reference
        .node_states
        .iter()
        .map(|x| x[8].abs().to_degrees())
        .fold(0.0, f64::max);
    assert!(bank <= offline_bank + 5.0, "{bank} vs {offline_bank}");
    assert!(o.attitude_error_std_max_deg() <= 0.05);
}

/// Failures: an 80 % loss of roll effectiveness from 300 s is absorbed (the SMC does not know
/// of it; the moments the reference needs are small against the surfaces' authority, so the
/// flight meets the normal-case bounds), while a total loss leaves the bank uncontrollable: the
/// run ends as its own failure (left the envelope, with a reason), not the program's.
#[test]
fn roll_effectiveness_losses_partial_absorbed_total_fails_the_run() {
    let mut cfg = PaperScenario::Normal.config();
    let mut fail = |effectiveness: f64| {
        cfg.failure = Some(reentry::simulation::ActuatorFailure {
            axis: 0,
            from_s: 300.0,
            effectiveness,
        });
        let o = fly(&cfg, &offline().reference, &CoeffFactors::NOMINAL).expect("valid");
        eprintln!(
            "roll effectiveness {effectiveness}: {:?}, terminal {:?}, attitude error std {:?}",
            o.status, o.terminal, o.attitude_error_std_deg
        );
        o
    };
    let partial = fail(0.2);
    assert_eq!(partial.status, FlightStatus::Completed);
    let te = &partial.terminal;
    assert!(
        te.altitude_m.abs() <= 120.0 && te.position_m <= 120.0,
        "{te:?}"
    );
    assert!(te.speed_mps.abs() <= 0.4, "{te:?}");
    let total = fail(0.0);
    assert!(
        matches!(total.status, FlightStatus::LeftEnvelope(_)),
        "{:?}",
        total.status
    );
    assert!(!total.status.reason().is_empty());
    assert!(total.final_time_s > 300.0 && total.final_time_s < offline().reference.tf_s);
    let healthy = normal().attitude_error_std_deg[2];
    assert!(total.attitude_error_std_deg[2] > 20.0 * healthy);
    // The bank could not follow: the command model was re-seeded at its leash.
    assert!(total.command_reseeds > 0);
    assert!(total.final_state.iter().all(|v| v.is_finite()));
}

/// Issue 27's case: a dispersed flight with less lift than the model believes (η_L0 1.15,
/// C_L0 being negative, is 3–11 % less lift over the flight's AOA range) and more drag
/// (η_D0 1.14), the kind that flew 46 % over the heating limit before the path guard. With
/// the dispersion campaign's settings (references 12 % inside the heating and dynamic-pressure
/// limits, the guard 6 %/5 % inside them) it stays inside every limit of the truth for the
/// whole flight and meets the campaign's success tolerances.
#[test]
fn a_low_lift_dispersed_flight_stays_inside_every_path_limit() {
    let (c, plan) = dispersion();
    let mut cfg = c.flight.clone();
    cfg.truth_eta.l0 = 1.15;
    cfg.truth_eta.d0 = 1.14;
    cfg.seed = 849;
    let o = fly(&cfg, &plan.reference, &c.mission.eta).expect("valid");
    assert_eq!(o.status, FlightStatus::Completed, "{:?}", o.status);
    let excess = o.path.excess_pct(&c.vehicle.limits);
    assert!(excess.iter().all(|e| *e <= 0.0), "{excess:?}");
    assert!(o.path_guard_s > 0.0, "the guard never had to act");
    let s = &c.success;
    let e = &o.terminal;
    assert!(e.altitude_m.abs() <= s.max_altitude_error_m, "{e:?}");
    assert!(e.position_m <= s.max_position_error_m, "{e:?}");
    assert!(e.speed_mps.abs() <= s.max_speed_error_mps, "{e:?}");
    assert!(
        o.target_miss_m <= s.target_miss_tolerance_m(),
        "{}",
        o.target_miss_m
    );
}

/// A replan's reference is available `iterations × iteration_s` after its start, whatever the
/// simulating machine's wall time: with 2 s an iteration the paper's first replan (from 120 s,
/// asked for 130 s) outlasts its window and switches at the first guidance tick after
/// 120 s + 2 s × its iterations,
/// and twice the same flight switch at the same instant.
#[test]
fn a_replan_is_switched_to_after_its_iterations_not_its_wall_time() {
    let mut cfg = PaperScenario::OnlineReplan.config();
    cfg.replan.iteration_s = 2.0;
    let reference = &offline().reference;
    let fly_it = || fly(&cfg, reference, &CoeffFactors::NOMINAL).expect("valid");
    let (a, b) = (fly_it(), fly_it());
    let first = &a.replans[0];
    let available_s = first.start_s + 2.0 * first.iterations as f64;
    assert!(
        available_s > 130.0,
        "the replan must outlast its window here: {first:?}"
    );
    let expected_s = available_s;
    let guidance_period_s = 1.0 / cfg.rates.guidance_hz;
    assert!(
        first.accepted
            && first.switch_s >= expected_s - 1e-9
            && first.switch_s < expected_s + guidance_period_s + 1e-9,
        "{first:?}, expected the switch at {expected_s} s"
    );
    assert!((first.delay_s - (first.switch_s - 130.0).max(0.0)).abs() < 1e-9);
    assert_eq!(first.switch_s, b.replans[0].switch_s);
    assert_eq!(a.terminal, b.terminal);
}

/// A flight that falls behind its reference replans from where it is (`[flight.replan.event]`
/// `altitude_error_m`, `speed_error_mps`: the LQR's Bryson bounds in the dispersion campaign).
/// Run 88 of `campaigns/dispersion.toml` (η_L0 1.04, η_L1 0.90, the air 5 % thinner) leaves
/// its first replan's reference by more than a bound before its estimates drift; a tracking
/// replan at 250 s then gives it a reference that starts where it is, and it completes inside
/// its limits and tolerances. (Run 72 showed the same until session 25, when the planner's
/// subproblems started from the last one's solution and its flight without the bounds, a
/// different plan within tolerance, completed too.) With the two bounds off (and the three event
/// replans of sessions 12–15) the same flight keeps chasing the old reference and is lost.
#[test]
fn a_flight_that_leaves_its_reference_replans_from_where_it_is() {
    use reentry::campaign::Campaign;
    use reentry::campaign::runner::{Faults, fly_run};
    let (c, plan) = dispersion();
    let fly_run_id = |c: &Campaign| {
        let inputs = c.inputs(88, c.strata().as_ref());
        fly_run(
            c,
            &plan.reference,
            &c.mission.eta,
            None,
            inputs,
            &Faults::none(),
        )
    };
    let row = fly_run_id(c);
    let o = row.outcome().expect("flown");
    let starts: Vec<f64> = o.replans.iter().map(|r| r.start_s).collect();
    eprintln!("tracking replans on: {:?} {:?}", o.status, starts);
    assert!(row.success(), "{:?}", o.status);
    assert!(
        o.path
            .excess_pct(&c.vehicle.limits)
            .iter()
            .all(|e| *e <= 0.0),
        "outside a limit"
    );
    // A replan between the first one and the drift replans of the low-speed terms: the
    // estimates have not drifted yet, the flight has.
    assert!(starts.iter().any(|&t| t > 150.0 && t < 400.0), "{starts:?}");

    let mut off = c.clone();
    let e = off.flight.replan.event.as_mut().expect("event replans");
    e.altitude_error_m = f64::INFINITY;
    e.speed_error_mps = f64::INFINITY;
    e.max_replans = 3;
    let row = fly_run_id(&off);
    let o = row.outcome().expect("flown");
    eprintln!(
        "tracking replans off: {:?} {:?}",
        o.status,
        o.replans.iter().map(|r| r.start_s).collect::<Vec<_>>()
    );
    assert!(!row.success());
}

/// The terminal manoeuvre needs its own mesh: run 817 of the dispersion campaign, its last
/// replan 440 s before the end, flown with the replans' mesh sized to their horizon
/// (`mesh_horizon_s`, 4 segments of 110 s for that replan), ends more than 1 m/s off the
/// terminal speed, since one polynomial cannot hold the final dive and pull-up and the flight
/// tracks a reference its dynamics do not follow; with a 150 s terminal window of 5 segments
/// (`end_window_s`) it ends within the 0.3 m/s of the full mesh (session 18: 0.2 m/s). The
/// case is the campaign's as it was measured then, its subproblems solved to 1e-8 (the
/// planner's default; the campaign now asks 1e-4).
#[test]
fn a_terminal_window_keeps_a_sized_mesh_on_the_terminal_speed() {
    let (c, plan) = dispersion();
    let strata = c.strata();
    let speed_error_mps = |end_window_s: f64| {
        let mut cfg = c.inputs(817, strata.as_ref()).flight;
        cfg.history_hz = 0.0;
        cfg.replan.planner.mesh_horizon_s = 1700.0;
        cfg.replan.planner.end_window_s = end_window_s;
        cfg.replan.planner.qp_tolerance = PlannerSettings::online().qp_tolerance;
        let o = fly(&cfg, &plan.reference, &c.mission.eta).expect("valid");
        assert_eq!(o.status, FlightStatus::Completed, "{:?}", o.status);
        let last = o.replans.last().expect("replans");
        assert!(
            last.start_s > 1200.0,
            "last replan at {:.0} s",
            last.start_s
        );
        o.terminal.speed_mps.abs()
    };
    let coarse = speed_error_mps(0.0);
    let windowed = speed_error_mps(150.0);
    assert!(coarse > 1.0, "without the window {coarse:.2} m/s");
    assert!(windowed <= 0.3, "with the window {windowed:.2} m/s");
}

/// A flight that has fallen back keeps its fallback's aim: run 53 of the dispersion campaign
/// finds its target out of reach at 1220 s and flies a plan aimed 2 km below it; its release
/// replan at 1304 s aims there again and converges (before, it stalled on the target and fell
/// back a second time), and the flight completes over the target that far below it. The
/// case is the campaign's as it was measured then, with the planner's defaults: subproblems
/// solved to 1e-8 (the campaign now asks 1e-4, and run 53's kept-aim replan then stalls) and
/// the penalty weights capped at 1e2 (under the campaign's 1e4 its replans converge onto the
/// nearest reachable plan instead, and the flight never falls back), and no budget on a
/// replan's iterations (the campaign's 40 end its stall before the fallback's ladder).
#[test]
fn a_later_replan_aims_where_the_flights_fallback_goes() {
    use reentry::simulation::{ReplanPath, ReplanStatus};
    let (c, plan) = dispersion();
    let mut cfg = c.inputs(53, c.strata().as_ref()).flight;
    cfg.history_hz = 0.0;
    cfg.replan.max_iterations = None;
    let online = PlannerSettings::online();
    cfg.replan.planner.qp_tolerance = online.qp_tolerance;
    cfg.replan.planner.virtual_control_cap = online.virtual_control_cap;
    cfg.replan.planner.miss_tolerance_m = online.miss_tolerance_m;
    let o = fly(&cfg, &plan.reference, &c.mission.eta).expect("valid");
    assert_eq!(o.status, FlightStatus::Completed, "{:?}", o.status);
    let fell = o
        .replans
        .iter()
        .position(|r| r.path == ReplanPath::Fallback && r.status == ReplanStatus::Stalled)
        .expect("a fallback");
    let drop_m = o.replans[fell].aim_drop_m;
    assert!(drop_m >= 1000.0, "{:?}", o.replans[fell]);
    let later = &o.replans[fell + 1..];
    assert!(!later.is_empty(), "no replan after the fallback");
    for r in later {
        assert_eq!(
            (r.status, r.path, r.aim_drop_m),
            (ReplanStatus::Converged, ReplanPath::Fallback, drop_m),
            "{r:?}"
        );
    }
    // Over the target, `drop_m` below it: the miss is the drop within the tolerances.
    assert!(
        (o.target_miss_m - drop_m).abs() <= c.success.max_altitude_error_m,
        "{} m from the target on a {drop_m} m fallback",
        o.target_miss_m
    );
}

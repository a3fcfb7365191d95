//! Planner regression set: online replan problems captured from real runs of
//! campaigns/dispersion.toml (`cargo run --release --example capture_replans`; how the set was
//! chosen is in tests/data/README.md). Every one must converge with the online planner's
//! settings and reach the target within 100 m: among them are starts beyond the heating limit,
//! which the recovery window must admit (docs/trajectory.md).

use rayon::prelude::*;
use reentry::trajectory::Status;
use reentry::trajectory::planner::{PlannerSettings, Stages};
use reentry::trajectory::replan::ReplanProblem;

fn problems() -> Vec<(String, ReplanProblem)> {
    named_problems(include_str!("data/replan_problems.jsonl"))
}

/// The problems of a JSON-lines capture, each named by its run and replan index.
fn named_problems(text: &str) -> Vec<(String, ReplanProblem)> {
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).expect("a JSON line");
            let name = format!("run {} replan {}", v["run_id"], v["replan"]);
            let p = serde_json::from_value(v["problem"].clone()).expect("a replan problem");
            (name, p)
        })
        .collect()
}

/// What a solve of one problem gave.
struct Solved {
    status: Status,
    miss_m: f64,
    wall_s: f64,
    planned_excess: f64,
}

#[test]
fn every_captured_replan_converges_to_its_target() {
    let set = problems();
    assert!(set.len() >= 40, "the set holds {} problems", set.len());
    let above = set
        .iter()
        .filter(|(_, p)| {
            let v = PlannerSettings::online().with_path_margins(&p.vehicle);
            let q = v.path_quantities(p.x0[0], p.x0[3], p.x0[6], &p.eta);
            q.heat_rate_w_m2 > v.limits.heat_rate_max_w_m2
        })
        .count();
    assert!(
        above >= 10,
        "only {above} problems start beyond the heating limit"
    );
    let settings = PlannerSettings::online();
    // Both planner paths are in the set: first replans seeded from the J_GPM1 reference
    // (ending ~2000 km from the target) run both stages; event replans seeded from a previous
    // replan's reference (ending at the target) the 12-state stage alone.
    let twelve_only: Vec<&str> = set
        .iter()
        .filter(|(_, p)| p.stages(&settings) == Stages::TwelveStateOnly)
        .map(|(n, _)| n.as_str())
        .collect();
    for (name, p) in &set {
        let miss = p.seed_miss_m();
        let first = p.t0_s < 121.0;
        assert!(
            if first { miss > 1e6 } else { miss < 100.0 },
            "{name}: seed ends {miss:.0} m from the target"
        );
    }
    assert_eq!(
        twelve_only.len(),
        set.iter().filter(|(_, p)| p.t0_s >= 121.0).count(),
        "12-state-only: {twelve_only:?}"
    );
    assert!(twelve_only.len() >= 9);
    let results: Vec<(String, Result<Solved, String>)> = set
        .par_iter()
        .map(|(name, p)| {
            let r = p.solve(&settings).map_err(|e| e.to_string()).map(|r| {
                let sol = &r.plan.reference;
                Solved {
                    status: sol.status,
                    miss_m: p.cost.target_miss_m(&p.vehicle, &sol.final_state()),
                    wall_s: r.plan.wall_s,
                    planned_excess: r.recovery.planned_max_excess,
                }
            });
            (name.clone(), r)
        })
        .collect();
    let mut bad = Vec::new();
    for (name, r) in &results {
        match r {
            Ok(s) => {
                eprintln!(
                    "{name}: {} miss {:.1} m, {:.2} s, planned excess {:+.2} %",
                    s.status.as_str(),
                    s.miss_m,
                    s.wall_s,
                    100.0 * s.planned_excess
                );
                let reached = s.miss_m <= 100.0;
                if s.status != Status::Converged || !reached {
                    bad.push(format!(
                        "{name}: {} miss {:.1} m",
                        s.status.as_str(),
                        s.miss_m
                    ));
                }
            }
            Err(e) => bad.push(format!("{name}: {e}")),
        }
    }
    assert!(
        bad.is_empty(),
        "{} of {} failed:\n{}",
        bad.len(),
        results.len(),
        bad.join("\n")
    );
}

/// Two event replans of lost flights, captured under the dispersion campaign's path-limit
/// margins (docs/trajectory.md, "What a stalled replan is"): run 50's at 1170 s and run 2's
/// at 790 s, both short of energy for the 30 km target.
fn stalled_problems() -> Vec<(String, ReplanProblem)> {
    named_problems(include_str!("data/stalled_replans.jsonl"))
}

/// `p` aimed `drop_m` below its target's altitude.
fn aimed_below(p: &ReplanProblem, drop_m: f64) -> ReplanProblem {
    let mut q = p.clone();
    if let reentry::trajectory::glide::ReentryCost::TargetMiss { altitude_m, .. } = &mut q.cost {
        *altitude_m -= drop_m;
    }
    q
}

/// The fallback's premise (`[flight.replan.fallback]`): a target out of reach stalls, and the
/// same problem aimed lower converges onto the lowered aim. And a stalled 3-DOF stage ends the
/// plan without a 12-state iteration.
#[test]
fn a_target_out_of_reach_stalls_and_a_lower_aim_converges() {
    let settings = PlannerSettings {
        heat_rate_margin: 0.12,
        dynamic_pressure_margin: 0.12,
        ..PlannerSettings::online()
    };
    let set = stalled_problems();
    assert_eq!(set.len(), 2);
    let (name50, p50) = &set[0];
    let (name2, p2) = &set[1];
    assert!(name50 == "run 50 replan 1" && name2 == "run 2 replan 2");
    let at_target = p50.solve(&settings).expect("solves");
    assert_eq!(at_target.plan.reference.status, Status::Stalled, "{name50}");
    let lower = aimed_below(p50, 1000.0);
    let r = lower.solve(&settings).expect("solves");
    let sol = &r.plan.reference;
    let miss = lower.cost.target_miss_m(&lower.vehicle, &sol.final_state());
    assert_eq!(sol.status, Status::Converged, "{name50} 1 km lower");
    assert!(
        miss < 10.0,
        "{name50} 1 km lower misses its aim by {miss:.1} m"
    );
    let to_target = p50.cost.target_miss_m(&p50.vehicle, &sol.final_state());
    assert!(
        (to_target - 1000.0).abs() < 10.0,
        "{name50} 1 km lower ends {to_target:.1} m from the target"
    );
    // Run 2 is short by more than 4 km: its 3-DOF stage stalls and the plan ends there.
    let deep = aimed_below(p2, 4000.0);
    assert_eq!(deep.stages(&settings), Stages::Both);
    let r = deep.solve(&settings).expect("solves");
    let pm = r.plan.point_mass.as_ref().expect("a 3-DOF stage");
    assert_eq!(pm.status, Status::Stalled, "{name2} 4 km lower, 3-DOF");
    assert_eq!(r.plan.reference.status, Status::Stalled);
    assert_eq!(r.plan.reference.iterations, 0, "no 12-state iteration");
}

/// Penalty escalation (`PlannerSettings::penalty_escalations`): run 50's replan stalls at an
/// infeasible stationary point of the ℓ1 merit (56 m from the target, defects of ~1e-4 buying
/// the rest); with its exact-penalty weights raised once it goes on to the feasible plan
/// nearest the target. That plan ends 367 m away; an independent re-solve of the same problem
/// from the stalled iterate with fixed weights of 1e4 (docs/trajectory.md, session 11) found
/// 389 m, a point the same distance off within the mesh's resolution.
#[test]
fn an_escalated_penalty_turns_a_stall_into_the_nearest_reachable_plan() {
    let settings = PlannerSettings {
        heat_rate_margin: 0.12,
        dynamic_pressure_margin: 0.12,
        penalty_escalations: 1,
        max_iterations: 80,
        ..PlannerSettings::online()
    };
    let set = stalled_problems();
    let (name, p50) = &set[0];
    assert_eq!(name, "run 50 replan 1");
    let r = p50.solve(&settings).expect("solves");
    let sol = &r.plan.reference;
    assert_eq!(sol.status, Status::Converged, "{name}: {}", sol.message);
    assert!(
        sol.max_defect <= settings.defect_tolerance,
        "defect {:.1e}",
        sol.max_defect
    );
    let miss = p50.cost.target_miss_m(&p50.vehicle, &sol.final_state());
    assert!(
        (300.0..450.0).contains(&miss),
        "{name} ends {miss:.1} m from the target"
    );
}

/// A mesh sized to the remaining horizon (`mesh_horizon_s`, laid out for the 1680–1700 s of a
/// first replan), with and without a 150 s terminal window of its own (`end_window_s`), keeps
/// the late replans of the set converged to their target within the set's 100 m on fewer
/// segments: the same points per second, fewer of them.
#[test]
fn late_replans_converge_on_a_mesh_sized_to_their_horizon() {
    let late: Vec<(String, ReplanProblem)> = problems()
        .into_iter()
        .filter(|(_, p)| p.t0_s > 700.0)
        .collect();
    assert!(late.len() >= 5, "only {} late replans", late.len());
    let runs: Vec<(f64, &(String, ReplanProblem))> = [0.0, 150.0]
        .into_iter()
        .flat_map(|w| late.iter().map(move |p| (w, p)))
        .collect();
    let faults: Vec<String> = runs
        .par_iter()
        .filter_map(|(end_window_s, (name, p))| {
            let settings = PlannerSettings {
                mesh_horizon_s: 1700.0,
                end_window_s: *end_window_s,
                ..PlannerSettings::online()
            };
            let name = format!("{name}, window {end_window_s} s");
            let horizon_s = p.guess.times_s.last().copied().unwrap_or(f64::NAN) - p.t0_s;
            let segments = settings.meshes(horizon_s).0.segments();
            if segments >= settings.segments {
                return Some(format!("{name}: {segments} segments"));
            }
            match p.solve(&settings) {
                Err(e) => Some(format!("{name}: {e}")),
                Ok(r) => {
                    let sol = &r.plan.reference;
                    let miss_m = p.cost.target_miss_m(&p.vehicle, &sol.final_state());
                    (sol.status != Status::Converged || miss_m.is_nan() || miss_m >= 100.0)
                        .then(|| format!("{name}: {:?}, {miss_m:.1} m from the target", sol.status))
                }
            }
        })
        .collect();
    assert!(faults.is_empty(), "{faults:#?}");
}

/// Three event replans whose target lies out of reach by 0.5–1.4 km, from flights of the
/// dispersion campaign's lowest lift-to-drag ratios (runs 53, 294 and 590 of seed 20261213,
/// captured with `capture_replans … ids=53,294,590`; tests/data/README.md), with the nearest
/// reachable plan of each found independently: the same problem collocated on 15 × 6
/// Legendre–Gauss points and solved by CasADi + IPOPT (`analysis/peer_replan.py`).
fn out_of_reach_problems() -> Vec<(String, ReplanProblem, f64)> {
    let peer_miss_m = [916.0, 1398.7, 497.5];
    named_problems(include_str!("data/out_of_reach_replans.jsonl"))
        .into_iter()
        .zip(peer_miss_m)
        .map(|((name, p), m)| (name, p, m))
        .collect()
}

/// J_GPM2 is a least-squares miss: with its target out of reach its optimum is the nearest
/// reachable plan, and the planner must converge there. Under the default cap of the
/// dynamics rows' penalty weights (1e2) each of these stalls 50–60 m from the target with
/// defects the cap makes cheaper than the miss; with the cap at 1e4 and the convergence test
/// on the miss itself (1 m an iteration) each converges onto the plan the independent solve
/// found, within 1 %. The peer's misses are mesh-converged (15 × 6, 15 × 8, 20 × 6 and 30 × 6
/// points agree within 0.1 m), so what is left (0.2–1 %) is where the planner stops: the miss
/// still moving by under a metre an iteration, the defects at their 1e-5 tolerance.
#[test]
fn a_target_out_of_reach_converges_onto_the_nearest_reachable_plan() {
    let margins = PlannerSettings {
        heat_rate_margin: 0.12,
        dynamic_pressure_margin: 0.12,
        qp_tolerance: 1e-4,
        ..PlannerSettings::online()
    };
    let reaching = PlannerSettings {
        virtual_control_cap: 1e4,
        miss_tolerance_m: 1.0,
        ..margins
    };
    let set = out_of_reach_problems();
    assert_eq!(set.len(), 3);
    let faults: Vec<String> = set
        .par_iter()
        .flat_map(|(name, p, peer_m)| {
            let mut faults = Vec::new();
            let capped = p.solve(&margins).expect("solves");
            let sol = &capped.plan.reference;
            let miss = p.cost.target_miss_m(&p.vehicle, &sol.final_state());
            if sol.status == Status::Converged || miss > 100.0 {
                faults.push(format!("{name}, cap 1e2: {:?} {miss:.1} m", sol.status));
            }
            let r = p.solve(&reaching).expect("solves");
            let sol = &r.plan.reference;
            let miss = p.cost.target_miss_m(&p.vehicle, &sol.final_state());
            if sol.status != Status::Converged
                || sol.max_defect > reaching.defect_tolerance
                || (miss - peer_m).abs() > 0.01 * peer_m
            {
                faults.push(format!(
                    "{name}, cap 1e4: {:?} {miss:.1} m (peer {peer_m} m), defect {:.1e}",
                    sol.status, sol.max_defect
                ));
            }
            faults
        })
        .collect();
    assert!(faults.is_empty(), "{faults:#?}");
}

/// Run 685's replan at 220 s (a lost flight of `campaigns/dispersion.toml`, its target out of
/// reach) on the planner's interior-point method: it ends as Clarabel's own does, `stalled`,
/// 3.5 km short, which the flight's fallback reads. From a cold start one of its subproblems
/// ended the method with a failed KKT solve (W = S Z⁻¹ spanning 40 orders of magnitude) and
/// Clarabel's rescue solved it; started from the last subproblem's solution the method solves
/// them all. The rescue itself is tested in `gpm/qp.rs`.
#[test]
fn a_replan_out_of_reach_on_the_interior_point_method_stalls_as_on_clarabel() {
    let set = named_problems(include_str!("data/ipm_rescue_replan.jsonl"));
    let (name, p) = &set[0];
    assert_eq!(name, "run 685 replan 1");
    let settings = PlannerSettings {
        heat_rate_margin: 0.12,
        dynamic_pressure_margin: 0.12,
        qp_tolerance: 1e-4,
        virtual_control_cap: 1e4,
        miss_tolerance_m: 1.0,
        qp_solver: reentry::trajectory::gpm::QpSolver::SegmentOrdered,
        ..PlannerSettings::online()
    };
    let r = p.solve(&settings).expect("solves");
    let sol = &r.plan.reference;
    assert_eq!(sol.status, Status::Stalled, "{name}: {}", sol.message);
    let miss = p.cost.target_miss_m(&p.vehicle, &sol.final_state());
    assert!((3000.0..4000.0).contains(&miss), "{name}: miss {miss:.1} m");
}

/// A plan's budget of SCP iterations (`PlannerSettings::iteration_budget`, which a flight's
/// replan sets from `[flight.replan] max_iterations`) counts both stages: spent in the 3-DOF
/// stage it ends the plan there, spent in the 12-state stage it ends that one, both
/// `iteration_limit`; a budget that does not bind changes nothing.
#[test]
fn a_plans_iteration_budget_counts_both_stages() {
    let set = named_problems(include_str!("data/replan_problems.jsonl"));
    let (name, p) = &set[0];
    let settings = PlannerSettings {
        heat_rate_margin: 0.12,
        dynamic_pressure_margin: 0.12,
        ..PlannerSettings::online()
    };
    let free = p.solve(&settings).expect("solves").plan;
    assert_eq!(free.reference.status, Status::Converged, "{name}");
    let its3 = free.point_mass.as_ref().expect("both stages").iterations;
    assert!(
        its3 >= 3 && free.reference.iterations >= 2,
        "{its3}, {}",
        free.reference.iterations
    );
    let with = |budget: usize| {
        p.solve(&PlannerSettings {
            iteration_budget: Some(budget),
            ..settings
        })
        .expect("solves")
        .plan
    };
    let in_3dof = with(its3 - 1);
    assert_eq!(
        in_3dof.reference.status,
        Status::IterationLimit,
        "{}",
        in_3dof.reference.message
    );
    assert!(
        in_3dof.reference.message.contains("3-DOF"),
        "{}",
        in_3dof.reference.message
    );
    assert_eq!(in_3dof.iterations(), its3 - 1);
    let in_12 = with(its3 + 1);
    assert_eq!(
        in_12.reference.status,
        Status::IterationLimit,
        "{}",
        in_12.reference.message
    );
    assert_eq!(in_12.iterations(), its3 + 1);
    let loose = with(free.iterations());
    assert_eq!(loose.reference.status, Status::Converged);
    assert_eq!(loose.reference.node_states, free.reference.node_states);
    assert_eq!(loose.reference.tf_s, free.reference.tf_s);
}

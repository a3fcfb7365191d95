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
    let text = include_str!("data/replan_problems.jsonl");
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

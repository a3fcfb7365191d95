//! Solves captured replan problems (JSON lines from `capture_replans`) with the online
//! planner's settings and prints one line each: status, iterations, wall time, planned miss
//! and path-limit recovery. Planner settings can be overridden as TOML on the command line,
//! to compare formulations on the same problems:
//!
//! ```sh
//! cargo run --release --example solve_replans -- tests/data/replan_problems.jsonl 'recovery_s = 30.0'
//! ```
//!
//! `SOLVE_REPLANS_VERBOSE=1` adds each iteration and the final state, `SOLVE_REPLANS_NODES=1`
//! the 3-DOF stage's nodes (an example may read the environment; the library does not).

use reentry::trajectory::planner::PlannerSettings;
use reentry::trajectory::replan::ReplanProblem;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        return Err("usage: solve_replans PROBLEMS.jsonl ['key = value' ...]".into());
    };
    let verbose = std::env::var_os("SOLVE_REPLANS_VERBOSE").is_some();
    let mut settings = PlannerSettings::online();
    if args.len() > 1 {
        // Overrides on top of the online settings.
        let mut table: toml::Table = toml::from_str(&toml::to_string(&settings)?)?;
        let over: toml::Table = toml::from_str(&args[1..].join("\n"))?;
        table.extend(over);
        settings = table.try_into()?;
    }
    let text = std::fs::read_to_string(path)?;
    let mut walls = Vec::new();
    let mut converged = 0;
    let mut n = 0;
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let v: serde_json::Value = serde_json::from_str(line)?;
        let p: ReplanProblem = serde_json::from_value(v["problem"].clone())?;
        n += 1;
        match p.solve(&settings) {
            Ok(r) => {
                let sol = &r.plan.reference;
                let miss = p.cost.target_miss_m(&p.vehicle, &sol.final_state());
                walls.push(r.plan.wall_s);
                if verbose {
                    let pm = r.plan.point_mass.as_ref().map(|p| p.history.as_slice());
                    for (stage, h) in [("3dof", pm.unwrap_or(&[])), ("12", &sol.history)] {
                        for it in h.iter() {
                            eprintln!(
                                "  {stage}: qp {} its {:.4} s ratio {:.3} accepted {} cost {:.6e} defect {:.1e} step {:.1e} vc {:.1e}",
                                it.qp_iterations,
                                it.qp_wall_s,
                                it.ratio,
                                it.accepted,
                                it.cost,
                                it.max_defect,
                                it.step,
                                it.virtual_control
                            );
                        }
                    }
                }
                // The 3-DOF stage's nodes (h, V, γ, α, σ), to see where a stalled plan sits.
                if std::env::var_os("SOLVE_REPLANS_NODES").is_some()
                    && let Some(pm) = r.plan.point_mass.as_ref()
                {
                    let nodes = pm.node_states.iter().zip(&pm.node_controls);
                    for (t, (x, u)) in pm.node_times_s.iter().zip(nodes) {
                        eprintln!(
                            "  node3: t {:7.1} h {:6.0} V {:6.1} gamma {:+.3} alpha {:5.2} bank {:+6.2}",
                            t,
                            x[0] - p.vehicle.earth.radius_m,
                            x[3],
                            x[4].to_degrees(),
                            u[0].to_degrees(),
                            u[1].to_degrees()
                        );
                    }
                }
                if verbose {
                    let xf = sol.final_state();
                    let (pm_tf, pm_h) = r
                        .plan
                        .point_mass
                        .as_ref()
                        .map_or((f64::NAN, f64::NAN), |pm| {
                            (pm.tf_s, pm.final_state()[0] - p.vehicle.earth.radius_m)
                        });
                    eprintln!(
                        "  final: t {:.1} s in [{:.1}, {:.1}], h {:.0} m, V {:.1} m/s, gamma {:.3} deg, alpha {:.2} deg, bank {:.2} deg; 3-DOF t {:.1} s, h {:.0} m",
                        sol.tf_s,
                        p.final_time_s[0],
                        p.final_time_s[1],
                        xf[0] - p.vehicle.earth.radius_m,
                        xf[3],
                        xf[4].to_degrees(),
                        xf[6].to_degrees(),
                        xf[8].to_degrees(),
                        pm_tf,
                        pm_h,
                    );
                    eprintln!(
                        "  start: h {:.0} m, V {:.1} m/s, gamma {:.3} deg, eta {:?}",
                        p.x0[0] - p.vehicle.earth.radius_m,
                        p.x0[3],
                        p.x0[4].to_degrees(),
                        p.eta.to_array()
                    );
                }
                if sol.status == reentry::trajectory::Status::Converged {
                    converged += 1;
                }
                let three = r.plan.point_mass.as_ref().map_or_else(
                    || "skipped (seed reaches the target)".to_string(),
                    |pm| {
                        format!(
                            "{} {} it {:.2} s",
                            pm.status.as_str(),
                            pm.iterations,
                            pm.wall_s
                        )
                    },
                );
                println!(
                    "run {:>4} replan {} t0 {:7.1}: {:<17} {:>3} it {:6.2} s  miss {:9.1} m  start {:+6.2} %  planned {:+6.2} %  recovered {:5.1} s  defect {:.1e} path {:.1e} 3dof {three}",
                    v["run_id"],
                    v["replan"],
                    p.t0_s,
                    sol.status.as_str(),
                    r.plan.iterations(),
                    r.plan.wall_s,
                    miss,
                    100.0 * r.recovery.start_excess,
                    100.0 * r.recovery.planned_max_excess,
                    r.recovery.recovered_after_s,
                    sol.max_defect,
                    sol.max_path_violation,
                );
            }
            Err(e) => println!("run {} replan {}: error {e}", v["run_id"], v["replan"]),
        }
    }
    walls.sort_by(f64::total_cmp);
    let q = |f: f64| walls[((walls.len() - 1) as f64 * f).round() as usize];
    if !walls.is_empty() {
        println!(
            "{converged}/{n} converged; wall median {:.2} s, p95 {:.2} s, max {:.2} s",
            q(0.5),
            q(0.95),
            q(1.0)
        );
    }
    Ok(())
}

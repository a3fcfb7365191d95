//! The paper's re-entry problems (eqs. 7–10) solved on the 12-state model.

use reentry::dynamics::EntryState;
use reentry::trajectory::reentry::{
    ReentryCost, ReentryProblem, TerminalConditions, offline_spec, open_loop_guess, solve_reentry,
};
use reentry::trajectory::{Mesh, ScpSettings, Status};
use reentry::vehicle::{CoeffFactors, Vehicle};

/// Not yet in the default run: from the open-loop guess the SQP needs more than 100
/// iterations (about 45 s here) to settle at ≈45.13° N. Run with
/// `cargo test --release --test gpm_reentry -- --ignored --nocapture`.
#[test]
#[ignore]
fn offline_max_latitude() {
    let vehicle = Vehicle::default();
    let eta = CoeffFactors::NOMINAL;
    let initial = EntryState::default();
    let terminal = TerminalConditions::default();
    let problem = ReentryProblem {
        vehicle,
        eta,
        cost: ReentryCost::MaxLatitude,
        moment_weight: 1e-4,
    };
    let spec = offline_spec(&vehicle, &initial, &terminal, (1000.0, 4000.0));
    let guess = open_loop_guess(
        &vehicle,
        &initial,
        &eta,
        18f64.to_radians(),
        -40f64.to_radians(),
        24_000.0,
    );
    let mesh = Mesh::uniform_total(
        std::env::var("SEGS")
            .map(|s| s.parse().unwrap())
            .unwrap_or(20),
        186,
    );
    let settings = ScpSettings {
        virtual_control_weight: 3.0,
        slack_weight: 3.0,
        virtual_control: std::env::var_os("NOVC").is_none(),
        ..ScpSettings::default()
    };
    let sol = solve_reentry(&problem, &spec, &mesh, &guess, settings).unwrap();
    for h in &sol.history {
        eprintln!(
            "cost {:.6} deg defect {:.2e} path {:.2e} step {:.2e} w {:.2e} ratio {:.3} {} qp {} {:.3}s",
            -sol_cost_deg(h.cost),
            h.max_defect,
            h.max_path_violation,
            h.step,
            h.trust_weight,
            h.ratio,
            h.accepted,
            h.qp_iterations,
            h.qp_wall_s
        );
    }
    let xf = sol.final_state();
    eprintln!(
        "status {:?} {}: lat {:.4} deg lon {:.4} deg tf {:.1} s, {} iterations, {:.2} s",
        sol.status,
        sol.message,
        xf[2].to_degrees(),
        xf[1].to_degrees(),
        sol.tf_s,
        sol.iterations,
        sol.wall_s
    );
    assert_eq!(sol.status, Status::Converged);
}

fn sol_cost_deg(c: f64) -> f64 {
    c.to_degrees()
}

//! The paper's re-entry problems (eqs. 7–10) solved on the 12-state model with moments as
//! controls, against an independent 3-DOF optimum and an open-loop propagation.

use nalgebra::SVector;
use reentry::dynamics::{EntryState, rk4_step, six_dof_rhs};
use reentry::trajectory::reentry::{
    PointMassProblem, ReentryCost, ReentryProblem, TerminalConditions, guess_from_point_mass,
    offline_spec, open_loop_guess, point_mass_guess, point_mass_spec, reentry_bounds,
};
use reentry::trajectory::{Gpm, Mesh, OptimalControlProblem, ScpSettings, Solution, Status};
use reentry::vehicle::{CoeffFactors, Vehicle};
use std::sync::OnceLock;

fn log<const NX: usize, const NU: usize>(name: &str, sol: &Solution<NX, NU>) {
    for (k, h) in sol.history.iter().enumerate() {
        eprintln!(
            "{name} {k:3}: cost {:.6e} defect {:.2e} path {:.2e} step {:.2e} w {:.2e} ratio {:.3} {} qp {} {:.3}s",
            h.cost, h.max_defect, h.max_path_violation, h.step, h.trust_weight, h.ratio, h.accepted, h.qp_iterations, h.qp_wall_s
        );
    }
    let xf = sol.boundary_states.last().unwrap();
    eprintln!(
        "{name}: {:?} {}: lat {:.5} deg lon {:.5} deg tf {:.1} s, {} iterations, {:.2} s",
        sol.status, sol.message, xf[2].to_degrees(), xf[1].to_degrees(), sol.tf_s, sol.iterations, sol.wall_s
    );
}

struct Offline {
    three_dof: Solution<6, 2>,
    twelve: Solution<12, 3>,
    problem: ReentryProblem,
}

/// The offline J_GPM1 problem: the 3-DOF optimum from an open-loop guess (α = 18°,
/// σ = −40°), then the 12-state problem from the 3-DOF optimum, both on 31 × 6 = 186 nodes.
fn offline() -> &'static Offline {
    static CELL: OnceLock<Offline> = OnceLock::new();
    CELL.get_or_init(|| {
        let vehicle = Vehicle::default();
        let eta = CoeffFactors::NOMINAL;
        let initial = EntryState::default();
        let spec = offline_spec(&vehicle, &initial, &TerminalConditions::default(), (1000.0, 4000.0));
        let guess = open_loop_guess(&vehicle, &initial, &eta, 18f64.to_radians(), -40f64.to_radians(), 24_000.0);
        let segs = std::env::var("SEGS").ok().and_then(|s| s.parse().ok()).unwrap_or(31);
        let mesh = Mesh::uniform_total(segs, 186);
        let pm = PointMassProblem { vehicle, eta, cost: ReentryCost::MaxLatitude };
        let spec3 = point_mass_spec(&spec);
        let three_dof = Gpm::new(&spec3, &mesh, ScpSettings::default())
            .unwrap()
            .solve(&pm, &spec3, &point_mass_guess(&guess))
            .unwrap();
        log("3dof", &three_dof);
        let mw = std::env::var("MW").ok().and_then(|s| s.parse().ok()).unwrap_or(1e-4);
        let problem = ReentryProblem { vehicle, eta, cost: ReentryCost::MaxLatitude, moment_weight: mw };
        let guess12 = guess_from_point_mass(&vehicle, &eta, &three_dof, 600);
        let tw = std::env::var("TW").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
        let twelve = Gpm::new(&spec, &mesh, ScpSettings { trust_weight: tw, ..ScpSettings::default() })
            .unwrap()
            .solve(&problem, &spec, &guess12)
            .unwrap();
        log("12", &twelve);
        Offline { three_dof, twelve, problem }
    })
}

#[test]
fn offline_max_latitude_converges_near_the_independent_3dof_optimum() {
    let o = offline();
    assert_eq!(o.three_dof.status, Status::Converged, "{}", o.three_dof.message);
    assert_eq!(o.twelve.status, Status::Converged, "{}", o.twelve.message);
    let lat3 = o.three_dof.final_state()[2].to_degrees();
    let lat12 = o.twelve.final_state()[2].to_degrees();
    // DESIGN.md §3: an independent 3-DOF optimum with these limits reaches ≈45.1° N.
    assert!((lat3 - 45.1).abs() < 0.2, "3-DOF optimum {lat3}");
    // The 12-state problem has more constraints: its optimum is at or below the 3-DOF one
    // (to the solvers' tolerance), and within 1.5° of 45.1° N.
    assert!(lat12 <= lat3 + 1e-4, "12-state {lat12} above 3-DOF {lat3}");
    assert!((lat12 - 45.1).abs() < 1.5, "12-state {lat12}");
    // Terminal conditions: 24 km, 760 m/s, −3°.
    let xf = o.twelve.final_state();
    let v = Vehicle::default();
    assert!((xf[0] - v.earth.radius_m - 24_000.0).abs() < 1.0);
    assert!((xf[3] - 760.0).abs() < 0.01);
    assert!((xf[4].to_degrees() + 3.0).abs() < 1e-4);
}

#[test]
fn offline_limits_hold_at_every_node() {
    let o = offline();
    let sol = &o.twelve;
    let v = &o.problem.vehicle;
    let (sb, cb) = reentry_bounds(v);
    let eps = 1e-9;
    for (k, x) in sol.node_states.iter().chain(&sol.boundary_states).enumerate() {
        for i in 0..12 {
            let tol = eps * (1.0 + sb.upper[i].abs());
            assert!(x[i] >= sb.lower[i] - tol && x[i] <= sb.upper[i] + tol, "point {k} state {i}: {}", x[i]);
        }
    }
    for (k, u) in sol.node_controls.iter().enumerate() {
        for i in 0..3 {
            assert!(u[i].abs() <= cb.upper[i] * (1.0 + 1e-9), "node {k} moment {i}: {}", u[i]);
        }
    }
    // Path constraints (eq. 5) at every collocation node, in their physical units.
    let mut worst = [0.0f64; 3];
    for (x, u) in sol.node_states.iter().zip(&sol.node_controls) {
        let mut g = [0.0; 3];
        o.problem.path(x, u, 0.0, &mut g);
        let p = v.path_quantities(x[0], x[3], x[6], &o.problem.eta);
        worst[0] = worst[0].max(p.heat_rate_w_m2);
        worst[1] = worst[1].max(p.dynamic_pressure_pa);
        worst[2] = worst[2].max(p.load_factor);
        assert!(g.iter().all(|&gi| gi <= 1e-6), "{g:?}");
    }
    eprintln!("max heat {:.0} W/m², q {:.0} Pa, n {:.3}", worst[0], worst[1], worst[2]);
    assert!(worst[0] <= v.limits.heat_rate_max_w_m2 * (1.0 + 1e-6));
    assert!(worst[1] <= v.limits.dynamic_pressure_max_pa * (1.0 + 1e-6));
    assert!(worst[2] <= v.limits.load_factor_max * (1.0 + 1e-6));
    // The heating limit is the active one (DESIGN.md §3).
    assert!(worst[0] >= 0.99 * v.limits.heat_rate_max_w_m2, "heating not active: {}", worst[0]);
}

#[test]
fn open_loop_propagation_of_the_optimal_moments_reproduces_the_final_state() {
    let o = offline();
    let sol = &o.twelve;
    let v = o.problem.vehicle;
    let eta = o.problem.eta;
    let mut x = SVector::<f64, 12>::from(sol.boundary_states[0]);
    let dt = 0.02;
    let n = ((sol.tf_s - sol.t0_s) / dt).round() as usize;
    let h = (sol.tf_s - sol.t0_s) / n as f64;
    let mut f = |t: f64, x: &SVector<f64, 12>| {
        let u = sol.control_at(t);
        SVector::from(six_dof_rhs(&v, &(*x).into(), &u, &eta))
    };
    for k in 0..n {
        x = rk4_step(&mut f, sol.t0_s + k as f64 * h, &x, h);
        let t = sol.t0_s + (k + 1) as f64 * h;
        if (k + 1) % 5000 == 0 {
            let c = sol.state_at(t);
            eprintln!(
                "t {t:7.1}: dα {:+.4}° dσ {:+.4}° dβ {:+.4}° dωy {:+.2e} dh {:+.1} m dV {:+.3}",
                (x[6] - c[6]).to_degrees(), (x[8] - c[8]).to_degrees(), (x[7] - c[7]).to_degrees(),
                x[10] - c[10], x[0] - c[0], x[3] - c[3]
            );
        }
    }
    let xf = sol.final_state();
    let r = xf[0];
    let dh = x[0] - xf[0];
    let dlat = r * (x[2] - xf[2]);
    let dlon = r * xf[2].cos() * (x[1] - xf[1]);
    let dpos = (dh * dh + dlat * dlat + dlon * dlon).sqrt();
    let dv = (x[3] - xf[3]).abs();
    eprintln!("propagated vs collocated final state: {dpos:.1} m ({dh:.1} m altitude), {dv:.3} m/s");
    assert!(dpos < 2000.0 && dv < 10.0, "{dpos} m, {dv} m/s");
}

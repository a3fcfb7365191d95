//! The paper's re-entry problems (eqs. 7–10) solved on the 12-state model with moments as
//! controls, against an independent 3-DOF optimum and an open-loop propagation.

#![allow(clippy::needless_range_loop)]

use nalgebra::SVector;
use reentry::dynamics::{rk4_step, six_dof_rhs};
use reentry::trajectory::glide::{
    ReentryCost, ReentryProblem, TerminalConditions, guess_from_reference, online_spec,
    reentry_bounds,
};
use reentry::trajectory::planner::{Plan, PlannerSettings, paper_offline, plan};
use reentry::trajectory::{OptimalControlProblem, Solution, Status};
use reentry::vehicle::{CoeffFactors, Vehicle};
use std::sync::OnceLock;

fn log<const NX: usize, const NU: usize>(name: &str, sol: &Solution<NX, NU>) {
    for (k, h) in sol.history.iter().enumerate() {
        eprintln!(
            "{name} {k:3}: cost {:.6e} defect {:.2e} path {:.2e} step {:.2e} w {:.2e} ratio {:.3} {} qp {} {:.3}s",
            h.cost,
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
    let xf = sol.boundary_states.last().unwrap();
    eprintln!(
        "{name}: {:?} {}: lat {:.5} deg lon {:.5} deg alt {:.1} m tf {:.1} s, {} iterations, {:.2} s",
        sol.status,
        sol.message,
        xf[2].to_degrees(),
        xf[1].to_degrees(),
        xf[0] - 6_378_137.0,
        sol.tf_s,
        sol.iterations,
        sol.wall_s
    );
}

fn log_plan(name: &str, p: &Plan) {
    if let Some(pm) = &p.point_mass {
        log(&format!("{name}/3dof"), pm);
    }
    log(&format!("{name}/12"), &p.reference);
    eprintln!("{name}: {} iterations, {:.2} s", p.iterations(), p.wall_s);
}

struct Offline {
    plan: Plan,
    problem: ReentryProblem,
}

/// The offline J_GPM1 problem from an open-loop guess (α = 18°, σ = −40°): 3-DOF optimum,
/// then the 12-state problem from it, both on 20 segments and 186 nodes.
fn offline() -> &'static Offline {
    static CELL: OnceLock<Offline> = OnceLock::new();
    CELL.get_or_init(|| {
        let (problem, spec, guess, settings) = paper_offline();
        let plan = plan(&problem, &spec, &guess, &settings).unwrap();
        log_plan("offline", &plan);
        Offline { plan, problem }
    })
}

#[test]
fn offline_max_latitude_converges_near_the_independent_3dof_optimum() {
    let o = offline();
    let three = o
        .plan
        .point_mass
        .as_ref()
        .expect("the offline plan runs both stages");
    let twelve = &o.plan.reference;
    assert_eq!(three.status, Status::Converged, "{}", three.message);
    assert_eq!(twelve.status, Status::Converged, "{}", twelve.message);
    let lat3 = three.final_state()[2].to_degrees();
    let lat12 = twelve.final_state()[2].to_degrees();
    // docs/numerics.md: an independent 3-DOF optimum with these limits reaches ≈45.1° N.
    assert!((lat3 - 45.1).abs() < 0.2, "3-DOF optimum {lat3}");
    // The 12-state problem has more constraints: its optimum is at or below the 3-DOF one
    // (to the solvers' tolerance), and within 1.5° of 45.1° N.
    assert!(lat12 <= lat3 + 1e-4, "12-state {lat12} above 3-DOF {lat3}");
    assert!((lat12 - 45.1).abs() < 1.5, "12-state {lat12}");
    // Terminal conditions: 24 km, 760 m/s, −3°.
    let xf = twelve.final_state();
    let v = Vehicle::default();
    assert!((xf[0] - v.earth.radius_m - 24_000.0).abs() < 1.0);
    assert!((xf[3] - 760.0).abs() < 0.01);
    assert!((xf[4].to_degrees() + 3.0).abs() < 1e-4);
}

#[test]
fn offline_limits_hold_at_every_node() {
    let o = offline();
    check_limits(&o.plan.reference, &o.problem, true);
}

fn check_limits(sol: &Solution<12, 3>, problem: &ReentryProblem, heating_active: bool) {
    let v = &problem.vehicle;
    let (sb, cb) = reentry_bounds(v);
    for (k, x) in sol
        .node_states
        .iter()
        .chain(&sol.boundary_states)
        .enumerate()
    {
        for i in 0..12 {
            let tol = 1e-9 * (1.0 + sb.upper[i].abs());
            assert!(
                x[i] >= sb.lower[i] - tol && x[i] <= sb.upper[i] + tol,
                "point {k} state {i}: {}",
                x[i]
            );
        }
    }
    for (k, u) in sol.node_controls.iter().enumerate() {
        for i in 0..3 {
            assert!(
                u[i].abs() <= cb.upper[i] * (1.0 + 1e-9),
                "node {k} moment {i}: {}",
                u[i]
            );
        }
    }
    // Path constraints (eq. 5) at every collocation node, in their physical units.
    let mut worst = [0.0f64; 3];
    for (x, u) in sol.node_states.iter().zip(&sol.node_controls) {
        let mut g = [0.0; 3];
        problem.path(x, u, 0.0, &mut g);
        let p = v.path_quantities(x[0], x[3], x[6], &problem.eta);
        worst[0] = worst[0].max(p.heat_rate_w_m2);
        worst[1] = worst[1].max(p.dynamic_pressure_pa);
        worst[2] = worst[2].max(p.load_factor);
        assert!(g.iter().all(|&gi| gi <= 1e-6), "{g:?}");
    }
    eprintln!(
        "max heat {:.0} W/m², q {:.0} Pa, n {:.3}",
        worst[0], worst[1], worst[2]
    );
    let tol = 1.0 + 1e-6;
    assert!(worst[0] <= v.limits.heat_rate_max_w_m2 * tol);
    assert!(worst[1] <= v.limits.dynamic_pressure_max_pa * tol);
    assert!(worst[2] <= v.limits.load_factor_max * tol);
    if heating_active {
        // The heating limit is the active one (docs/numerics.md).
        assert!(
            worst[0] >= 0.99 * v.limits.heat_rate_max_w_m2,
            "heating not active: {}",
            worst[0]
        );
    }
}

#[test]
fn open_loop_propagation_of_the_optimal_moments_reproduces_the_final_state() {
    let o = offline();
    let sol = &o.plan.reference;
    let v = o.problem.vehicle;
    let eta = o.problem.eta;
    let mut x = SVector::<f64, 12>::from(sol.boundary_states[0]);
    let n = ((sol.tf_s - sol.t0_s) / 0.02).round() as usize;
    let h = (sol.tf_s - sol.t0_s) / n as f64;
    let mut f = |t: f64, x: &SVector<f64, 12>| {
        let u = sol.control_at(t);
        SVector::from(six_dof_rhs(&v, &(*x).into(), &u, &eta))
    };
    for k in 0..n {
        x = rk4_step(&mut f, sol.t0_s + k as f64 * h, &x, h);
    }
    let xf = sol.final_state();
    let r = xf[0];
    let dh = x[0] - xf[0];
    let dlat = r * (x[2] - xf[2]);
    let dlon = r * xf[2].cos() * (x[1] - xf[1]);
    let dpos = (dh * dh + dlat * dlat + dlon * dlon).sqrt();
    let dv = (x[3] - xf[3]).abs();
    eprintln!(
        "propagated vs collocated final state: {dpos:.1} m ({dh:.1} m altitude), {dv:.3} m/s"
    );
    assert!(dpos < 2000.0 && dv < 10.0, "{dpos} m, {dv} m/s");
}

/// The online J_GPM2 problem (paper section 4.4): from the offline reference's state at 120 s,
/// with the coefficient errors C_D +10 % and C_L0 −20 %, to (50° E, 25° N, 30 km) at 760 m/s
/// and −3°, on 89 nodes.
#[test]
fn online_replan_reaches_the_target() {
    let o = offline();
    let t0 = 120.0;
    let x0 = o.plan.reference.state_at(t0);
    let eta = CoeffFactors {
        d0: 1.1,
        d1: 1.1,
        d2: 1.1,
        l0: 0.8,
        ..CoeffFactors::NOMINAL
    };
    let settings = PlannerSettings::online();
    let v = o.problem.vehicle;
    let terminal = TerminalConditions::default();
    let spec = online_spec(
        &v,
        t0,
        &x0,
        &terminal,
        (
            t0 + settings.final_time_min_s,
            t0 + settings.final_time_max_s,
        ),
    );
    let target = (30_000.0, 50.0, 25.0);
    let problem = ReentryProblem {
        vehicle: v,
        eta,
        cost: ReentryCost::TargetMiss {
            altitude_m: target.0,
            longitude_deg: target.1,
            latitude_deg: target.2,
        },
        moment_weight: settings.moment_weight,
    };
    let guess = guess_from_reference(&o.plan.reference, t0, 400);
    let p = plan(&problem, &spec, &guess, &settings).unwrap();
    log_plan("online", &p);
    assert_eq!(
        p.reference.status,
        Status::Converged,
        "{}",
        p.reference.message
    );
    let xf = p.reference.final_state();
    let r_t = v.earth.radius_m + target.0;
    let (lon_t, lat_t) = (target.1.to_radians(), target.2.to_radians());
    let dh = xf[0] - r_t;
    let dn = r_t * (xf[2] - lat_t);
    let de = r_t * lat_t.cos() * (xf[1] - lon_t);
    let miss = (dh * dh + dn * dn + de * de).sqrt();
    eprintln!(
        "online miss {miss:.2} m (altitude {dh:.2} m), tf {:.1} s",
        p.reference.tf_s
    );
    assert!(miss < 100.0, "miss {miss} m");
    assert!((xf[3] - 760.0).abs() < 0.01 && (xf[4].to_degrees() + 3.0).abs() < 1e-4);
    check_limits(&p.reference, &problem, false);
}

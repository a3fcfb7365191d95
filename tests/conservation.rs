//! Conservation laws and closed-form motions of the dynamics.

use nalgebra::SVector;
use reentry::dynamics::attitude::attitude_rhs;
use reentry::dynamics::{point_mass_rhs, rk4_step};
use reentry::vehicle::{CoeffFactors, Vehicle};

#[test]
fn keplerian_energy_and_angular_momentum_are_conserved() {
    // No atmosphere and no Earth rotation: the point-mass equations describe a Kepler orbit.
    let mut veh = Vehicle::default();
    veh.atmosphere.rho0_kg_m3 = 0.0;
    veh.earth.omega_rad_s = 0.0;
    let mu = veh.earth.mu_m3_s2;
    let eta = CoeffFactors::NOMINAL;
    let energy = |x: &SVector<f64, 6>| 0.5 * x[3] * x[3] - mu / x[0];
    let momentum = |x: &SVector<f64, 6>| x[0] * x[3] * x[4].cos();
    let mut x = SVector::<f64, 6>::new(
        veh.earth.radius_m + 60_000.0,
        0.0,
        0.0,
        7500.0,
        0.0,
        45f64.to_radians(),
    );
    let (e0, h0) = (energy(&x), momentum(&x));
    let mut f = |_t: f64, x: &SVector<f64, 6>| {
        SVector::from(point_mass_rhs(&veh, &(*x).into(), 0.2, 0.3, &eta))
    };
    let dt = 0.1;
    let mut max_lat: f64 = 0.0;
    for k in 0..20_000 {
        x = rk4_step(&mut f, k as f64 * dt, &x, dt);
        max_lat = max_lat.max(x[2].abs());
        let de = ((energy(&x) - e0) / e0).abs();
        let dh = ((momentum(&x) - h0) / h0).abs();
        assert!(
            de < 1e-9 && dh < 1e-9,
            "t = {} s: dE/E = {de:e}, dh/h = {dh:e}",
            k as f64 * dt
        );
    }
    // An orbit inclined 45° reaches 45° of latitude.
    assert!(
        (max_lat.to_degrees() - 45.0).abs() < 0.01,
        "max latitude {}",
        max_lat.to_degrees()
    );
}

fn body_rates_rhs(veh: &Vehicle, w: &SVector<f64, 3>, m: [f64; 3]) -> SVector<f64, 3> {
    let att = [0.1, 0.0, 0.2, w[0], w[1], w[2]];
    let d = attitude_rhs(veh, &att, 0.0, 5000.0, 9.0, 1.0e4, &m);
    SVector::<f64, 3>::new(d[3], d[4], d[5])
}

#[test]
fn torque_free_rigid_body_conserves_energy_and_angular_momentum() {
    // Three distinct inertias so the motion is not trivial (tumbling about all axes).
    let veh = Vehicle {
        ixx_kg_m2: 45.0,
        iyy_kg_m2: 570.0,
        izz_kg_m2: 620.0,
        ..Vehicle::default()
    };
    let i = veh.inertia_kg_m2();
    let energy = |w: &SVector<f64, 3>| {
        0.5 * (i[0] * w[0].powi(2) + i[1] * w[1].powi(2) + i[2] * w[2].powi(2))
    };
    let h2 = |w: &SVector<f64, 3>| {
        ((i[0] * w[0]).powi(2) + (i[1] * w[1]).powi(2) + (i[2] * w[2]).powi(2)).sqrt()
    };
    let mut w = SVector::<f64, 3>::new(0.3, 0.1, -0.2);
    let (e0, h0) = (energy(&w), h2(&w));
    let w_start = w;
    let mut f = |_t: f64, w: &SVector<f64, 3>| body_rates_rhs(&veh, w, [0.0; 3]);
    let dt = 1e-3;
    for k in 0..100_000 {
        w = rk4_step(&mut f, k as f64 * dt, &w, dt);
    }
    assert!((w - w_start).norm() > 0.01, "the body rates did change");
    assert!(((energy(&w) - e0) / e0).abs() < 1e-9);
    assert!(((h2(&w) - h0) / h0).abs() < 1e-9);
}

#[test]
fn constant_moment_gives_analytic_angular_acceleration() {
    let veh = Vehicle::default();
    for axis in 0..3 {
        let mut m = [0.0; 3];
        m[axis] = 2.5;
        let mut w = SVector::<f64, 3>::zeros();
        let mut f = |_t: f64, w: &SVector<f64, 3>| body_rates_rhs(&veh, w, m);
        for k in 0..1000 {
            w = rk4_step(&mut f, k as f64 * 0.01, &w, 0.01);
        }
        let expected = 2.5 / veh.inertia_kg_m2()[axis] * 10.0;
        for j in 0..3 {
            let want = if j == axis { expected } else { 0.0 };
            assert!(
                (w[j] - want).abs() < 1e-12,
                "axis {axis}, component {j}: {}",
                w[j]
            );
        }
    }
}

#[test]
fn rolling_about_the_velocity_vector_changes_only_the_bank() {
    // Body rates (p, q, r) = Ω (cos α, 0, sin α) rotate the body about the velocity vector:
    // with no aerodynamic or gravity turn, α and β hold and σ̇ = Ω.
    let veh = Vehicle::default();
    let (alpha, omega) = (20f64.to_radians(), 0.05);
    let att = [
        alpha,
        0.0,
        0.3,
        omega * alpha.cos(),
        0.0,
        omega * alpha.sin(),
    ];
    let d = attitude_rhs(&veh, &att, 0.0, 5000.0, 0.0, 0.0, &[0.0; 3]);
    assert!(d[0].abs() < 1e-15 && d[1].abs() < 1e-15, "{d:?}");
    assert!((d[2] - omega).abs() < 1e-15);
}

#[test]
fn equilibrium_glide_needs_no_pitch_rate_when_lift_balances_gravity() {
    // α̇ = ω_y + (m g cos γ cos σ − L)/(m V): when L = m g cos γ cos σ and β = 0, α̇ = ω_y.
    let veh = Vehicle::default();
    let (g, gamma, sigma) = (9.5, -0.02f64, 0.4f64);
    let lift = veh.mass_kg * g * gamma.cos() * sigma.cos();
    let att = [0.2, 0.0, sigma, 0.0, 0.003, 0.0];
    let d = attitude_rhs(&veh, &att, gamma, 4000.0, g, lift, &[0.0; 3]);
    assert!((d[0] - 0.003).abs() < 1e-15);
}

//! The spherical point-mass equations (docs/dynamics.md) against an independent formulation:
//! Newton's law in the rotating Earth-fixed frame, in Cartesian coordinates, with gravity,
//! Coriolis, centripetal and aerodynamic forces, integrated separately and converted.

use nalgebra::{SVector, Vector3};
use reentry::dynamics::{point_mass_rhs, rk4_step};
use reentry::vehicle::{CoeffFactors, Vehicle};

fn spherical_to_cartesian(x: &[f64; 6]) -> (Vector3<f64>, Vector3<f64>) {
    let [r, th, ph, v, ga, ps] = *x;
    let up = Vector3::new(ph.cos() * th.cos(), ph.cos() * th.sin(), ph.sin());
    let east = Vector3::new(-th.sin(), th.cos(), 0.0);
    let north = Vector3::new(-ph.sin() * th.cos(), -ph.sin() * th.sin(), ph.cos());
    let vel = (east * (ga.cos() * ps.sin()) + north * (ga.cos() * ps.cos()) + up * ga.sin()) * v;
    (up * r, vel)
}

/// Acceleration in the rotating frame: gravity − 2ω×v − ω×(ω×R) + (lift + drag)/m.
fn cartesian_rhs(
    veh: &Vehicle,
    s: &SVector<f64, 6>,
    alpha: f64,
    sigma: f64,
    eta: &CoeffFactors,
) -> SVector<f64, 6> {
    let pos = Vector3::new(s[0], s[1], s[2]);
    let vel = Vector3::new(s[3], s[4], s[5]);
    let w = Vector3::new(0.0, 0.0, veh.earth.omega_rad_s);
    let r = pos.norm();
    let v = vel.norm();
    let (l, d) = veh.lift_drag(r, v, alpha, eta);
    let vhat = vel / v;
    let up = pos / r;
    let lift_up = (up - vhat * up.dot(&vhat)).normalize();
    let right = vhat.cross(&lift_up);
    let aero = (lift_up * sigma.cos() + right * sigma.sin()) * l - vhat * d;
    let acc =
        -pos * (veh.earth.mu_m3_s2 / r.powi(3)) - w.cross(&vel) * 2.0 - w.cross(&w.cross(&pos))
            + aero / veh.mass_kg;
    SVector::<f64, 6>::new(vel.x, vel.y, vel.z, acc.x, acc.y, acc.z)
}

#[test]
fn spherical_equations_match_cartesian_newton_over_600_s() {
    let veh = Vehicle::default();
    let eta = CoeffFactors::NOMINAL;
    let (alpha, sigma) = (15f64.to_radians(), 40f64.to_radians());
    let x0 = [
        veh.earth.radius_m + 60_000.0,
        20f64.to_radians(),
        10f64.to_radians(),
        6400.0,
        -1f64.to_radians(),
        60f64.to_radians(),
    ];
    let (p0, v0) = spherical_to_cartesian(&x0);
    let mut sph = SVector::<f64, 6>::from(x0);
    let mut cart = SVector::<f64, 6>::new(p0.x, p0.y, p0.z, v0.x, v0.y, v0.z);
    let h = 0.05;
    let mut f_sph = |_t: f64, x: &SVector<f64, 6>| {
        SVector::from(point_mass_rhs(&veh, &(*x).into(), alpha, sigma, &eta))
    };
    let mut f_cart = |_t: f64, x: &SVector<f64, 6>| cartesian_rhs(&veh, x, alpha, sigma, &eta);
    for k in 0..12_000 {
        let t = k as f64 * h;
        sph = rk4_step(&mut f_sph, t, &sph, h);
        cart = rk4_step(&mut f_cart, t, &cart, h);
    }
    let (p, v) = spherical_to_cartesian(&sph.into());
    let dp = (p - Vector3::new(cart[0], cart[1], cart[2])).norm();
    let dv = (v.norm() - Vector3::new(cart[3], cart[4], cart[5]).norm()).abs();
    eprintln!("cartesian check: |dp| = {dp:.3e} m, |dV| = {dv:.3e} m/s, final {sph:?}");
    // The flight really did something: it turned and lost speed.
    assert!(
        sph[3] < 6000.0 && (sph[5] - x0[5]).abs() > 0.1,
        "state {sph:?}"
    );
    assert!(dp < 1.0, "position differs by {dp} m");
    assert!(dv < 1e-3, "speed differs by {dv} m/s");
}

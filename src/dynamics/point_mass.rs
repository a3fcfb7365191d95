//! Rotating-Earth point-mass equations of motion (DESIGN.md §4; Vinh, Busemann & Culp 1980).
//!
//! This replaces the paper's typeset eq. 1, which has three errors: ω_e r² for ω_e² r in dV/dt,
//! the missing Coriolis term 2ω_e V cos φ sin ψ in dγ/dt, and a sign in dφ/dt inconsistent with
//! a heading measured clockwise from north.

use crate::scalar::Real;
use crate::vehicle::{CoeffFactors, Vehicle};

/// Time derivative of the point-mass state (r, θ, φ, V, γ, ψ) for AOA `alpha_rad` and bank
/// `sigma_rad` (paper eq. 1 in its standard form). Side force is neglected (BTT vehicle).
#[inline]
pub fn point_mass_rhs<T: Real>(
    vehicle: &Vehicle,
    x: &[T; 6],
    alpha_rad: T,
    sigma_rad: T,
    eta: &CoeffFactors,
) -> [T; 6] {
    let (l, d) = vehicle.lift_drag(x[0], x[3], alpha_rad, eta);
    point_mass_rhs_with_forces(vehicle, x, l, d, sigma_rad.sin_cos())
}

/// The same equations with the lift `l_n` and drag `d_n` (N) already computed, so that the
/// 6-DOF model evaluates the aerodynamics once.
#[inline]
pub fn point_mass_rhs_with_forces<T: Real>(
    vehicle: &Vehicle,
    x: &[T; 6],
    l_n: T,
    d_n: T,
    (ss, cs): (T, T),
) -> [T; 6] {
    let [r, _theta, phi, v, gamma, psi] = *x;
    let w = vehicle.earth.omega_rad_s;
    let inv_m = 1.0 / vehicle.mass_kg;
    let g = vehicle.earth.gravity(r);
    let (sg, cg) = gamma.sin_cos();
    let (sp, cp) = psi.sin_cos();
    let (sf, cf) = phi.sin_cos();
    let inv_r = r.recip();
    let inv_v = v.recip();
    let w2r = r * (w * w);

    let r_dot = v * sg;
    let theta_dot = v * cg * sp * inv_r / cf;
    let phi_dot = v * cg * cp * inv_r;
    let v_dot = -d_n * inv_m - g * sg + w2r * cf * (sg * cf - cg * sf * cp);
    let gamma_dot = (l_n * cs * inv_m
        + (v * v * inv_r - g) * cg
        + v * cf * sp * (2.0 * w)
        + w2r * cf * (cg * cf + sg * cp * sf))
        * inv_v;
    let psi_dot = (l_n * ss * inv_m / cg + v * v * inv_r * cg * sp * sf / cf
        - v * (sg / cg * cp * cf - sf) * (2.0 * w)
        + w2r / cg * sf * cf * sp)
        * inv_v;
    [r_dot, theta_dot, phi_dot, v_dot, gamma_dot, psi_dot]
}

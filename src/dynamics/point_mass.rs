//! Rotating-Earth point-mass equations of motion (docs/dynamics.md; Vinh, Busemann & Culp 1980).
//!
//! This replaces the paper's typeset eq. 1, which has three errors: ω_e r² for ω_e² r in dV/dt,
//! the missing Coriolis term 2ω_e V cos φ sin ψ in dγ/dt, and a sign in dφ/dt inconsistent with
//! a heading measured clockwise from north.

use super::idx;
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
    let (l, d) = vehicle.lift_drag(x[idx::R], x[idx::V], alpha_rad, eta);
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
    sin_cos_sigma: (T, T),
) -> [T; 6] {
    PointMassTerms::new(vehicle, x).rhs(vehicle, l_n, d_n, sin_cos_sigma)
}

/// What eq. 1 needs of the state besides the aerodynamic forces: the sines and cosines of φ,
/// γ, ψ, the reciprocals of r and V, gravity. They are most of an evaluation's cost, and the
/// right-hand side is affine in (L, D) once they are known, so evaluations at one state with
/// different forces (the UKF's sigma points that differ only in their factors) share them.
#[derive(Debug, Clone, Copy)]
pub struct PointMassTerms<T> {
    /// Speed V, m/s.
    pub v_mps: T,
    /// (sin φ, cos φ) of the latitude.
    pub sin_cos_phi: (T, T),
    /// (sin γ, cos γ) of the flight-path angle.
    pub sin_cos_gamma: (T, T),
    /// (sin ψ, cos ψ) of the heading.
    pub sin_cos_psi: (T, T),
    inv_r: T,
    inv_v: T,
    g: T,
    w2r: T,
}

impl<T: Real> PointMassTerms<T> {
    /// The terms at the point-mass state `x` = (r, θ, φ, V, γ, ψ).
    #[inline]
    pub fn new(vehicle: &Vehicle, x: &[T; 6]) -> Self {
        let [r, _theta, phi, v, gamma, psi] = *x;
        Self::with_trig(vehicle, r, v, phi.sin_cos(), gamma.sin_cos(), psi.sin_cos())
    }

    /// The terms from r, V and the sines and cosines of φ, γ, ψ obtained otherwise.
    #[inline]
    pub fn with_trig(
        vehicle: &Vehicle,
        r_m: T,
        v_mps: T,
        sin_cos_phi: (T, T),
        sin_cos_gamma: (T, T),
        sin_cos_psi: (T, T),
    ) -> Self {
        let w = vehicle.earth.omega_rad_s;
        Self {
            v_mps,
            sin_cos_phi,
            sin_cos_gamma,
            sin_cos_psi,
            inv_r: r_m.recip(),
            inv_v: v_mps.recip(),
            g: vehicle.earth.gravity(r_m),
            w2r: r_m * (w * w),
        }
    }

    /// Gravity μ/r², m/s².
    #[inline]
    pub fn gravity_mps2(&self) -> T {
        self.g
    }

    /// Eq. 1's (ṙ, θ̇, φ̇, V̇, γ̇, ψ̇) with lift `l_n`, drag `d_n` (N) and bank (sin σ, cos σ).
    #[inline]
    pub fn rhs(&self, vehicle: &Vehicle, l_n: T, d_n: T, (ss, cs): (T, T)) -> [T; 6] {
        let w = vehicle.earth.omega_rad_s;
        let inv_m = 1.0 / vehicle.mass_kg;
        let (v, g, inv_r, inv_v, w2r) = (self.v_mps, self.g, self.inv_r, self.inv_v, self.w2r);
        let (sg, cg) = self.sin_cos_gamma;
        let (sp, cp) = self.sin_cos_psi;
        let (sf, cf) = self.sin_cos_phi;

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
}

impl PointMassTerms<f64> {
    /// The terms at `to`, a small step from `from` whose terms these are: the sines and
    /// cosines by the angle-addition theorem (see [`crate::scalar::rotate_small`]) instead of
    /// library calls. `None` when an angle moves more than the series allow.
    #[inline]
    pub fn shifted(&self, vehicle: &Vehicle, from: &[f64; 6], to: &[f64; 6]) -> Option<Self> {
        use crate::scalar::{rotate_small, series_fits};
        let d = [to[2] - from[2], to[4] - from[4], to[5] - from[5]];
        if !series_fits(&d) {
            return None;
        }
        Some(Self::with_trig(
            vehicle,
            to[0],
            to[3],
            rotate_small(self.sin_cos_phi, d[0]),
            rotate_small(self.sin_cos_gamma, d[1]),
            rotate_small(self.sin_cos_psi, d[2]),
        ))
    }
}

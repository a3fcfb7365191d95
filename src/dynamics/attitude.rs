//! Attitude equations of the paper's eq. 2: flow-angle kinematics (α, β, σ) and Euler's
//! rigid-body equations for the body rates with principal inertias.
//!
//! Body axes are x forward, y right, z down (paper, below eq. 8), so ω_y is the pitch rate and
//! ω_z the yaw rate. The flow-angle equations are the paper's: the velocity vector's rotation is
//! driven by lift and gravity only. The Earth-rate terms they omit are of order ω_e
//! (≈ 0.004 °/s), far below the tracking errors that matter here (see docs/dynamics.md).

use crate::scalar::Real;
use crate::vehicle::Vehicle;

/// Derivatives of (α, β, σ, ω_x, ω_y, ω_z), eq. 2.
///
/// `gamma_rad`, `v_mps` and `g_mps2` come from the point-mass state; `lift_n` is the lift at
/// the current α; `moments_n_m` are (M_x, M_y, M_z).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn attitude_rhs<T: Real>(
    vehicle: &Vehicle,
    att: &[T; 6],
    gamma_rad: T,
    v_mps: T,
    g_mps2: T,
    lift_n: T,
    moments_n_m: &[T; 3],
) -> [T; 6] {
    attitude_rhs_with_trig(
        vehicle,
        att,
        &FlowAngleTrig::new(att[0], att[1], att[2]),
        gamma_rad.sin_cos(),
        v_mps,
        g_mps2,
        lift_n,
        moments_n_m,
    )
}

/// The sines and cosines of the flow angles (α, β, σ), computed once for eq. 2 and eq. 1
/// (which needs σ's) and carried to nearby states by [`FlowAngleTrig::shifted`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowAngleTrig<T> {
    /// (sin α, cos α).
    pub alpha: (T, T),
    /// (sin β, cos β).
    pub beta: (T, T),
    /// (sin σ, cos σ).
    pub sigma: (T, T),
}

impl<T: Real> FlowAngleTrig<T> {
    /// The sines and cosines of α, β, σ (rad).
    #[inline]
    pub fn new(alpha: T, beta: T, sigma: T) -> Self {
        Self {
            alpha: alpha.sin_cos(),
            beta: beta.sin_cos(),
            sigma: sigma.sin_cos(),
        }
    }
}

impl FlowAngleTrig<f64> {
    /// The values after the flow angles moved by `d` = (Δα, Δβ, Δσ), by the angle-addition
    /// theorem; `None` when a change is too large for its series.
    #[inline]
    pub fn shifted(&self, d: [f64; 3]) -> Option<Self> {
        use crate::scalar::{rotate_small, series_fits};
        if !series_fits(&d) {
            return None;
        }
        Some(Self {
            alpha: rotate_small(self.alpha, d[0]),
            beta: rotate_small(self.beta, d[1]),
            sigma: rotate_small(self.sigma, d[2]),
        })
    }
}

/// [`attitude_rhs`] with the flow angles' and γ's sines and cosines given.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn attitude_rhs_with_trig<T: Real>(
    vehicle: &Vehicle,
    att: &[T; 6],
    trig: &FlowAngleTrig<T>,
    (sg, cg): (T, T),
    v_mps: T,
    g_mps2: T,
    lift_n: T,
    moments_n_m: &[T; 3],
) -> [T; 6] {
    let [_alpha, _beta, _sigma, wx, wy, wz] = *att;
    let m = vehicle.mass_kg;
    let (sa, ca) = trig.alpha;
    let (sb, cb) = trig.beta;
    let (ss, cs) = trig.sigma;
    let tb = sb / cb;
    let tg = sg / cg;
    let inv_mv = (v_mps * m).recip();
    let mg_cg = g_mps2 * cg * m;
    let stab_roll = wx * ca + wz * sa;

    let alpha_dot = wy - tb * stab_roll + (mg_cg * cs - lift_n) * inv_mv / cb;
    let beta_dot = wx * sa - wz * ca + g_mps2 * cg * ss / v_mps;
    let sigma_dot = stab_roll / cb + (-mg_cg * cs * tb + lift_n * (tg * ss + tb)) * inv_mv;

    let [ixx, iyy, izz] = vehicle.inertia_kg_m2();
    let [mx, my, mz] = *moments_n_m;
    let wx_dot = (mx - wy * wz * (izz - iyy)) * (1.0 / ixx);
    let wy_dot = (my - wx * wz * (ixx - izz)) * (1.0 / iyy);
    let wz_dot = (mz - wx * wy * (iyy - ixx)) * (1.0 / izz);
    [alpha_dot, beta_dot, sigma_dot, wx_dot, wy_dot, wz_dot]
}

/// Body rates ω that give the kinematic flow-angle rates `rates` = (α̇, β̇, σ̇) at (α, β): the
/// ω-dependent part of eq. 2 (the paper's eq. 27) inverted (eq. 30). The velocity-related
/// terms of eq. 2 are the caller's to subtract first.
pub fn body_rates_for_flow_rates(alpha: f64, beta: f64, rates: [f64; 3]) -> [f64; 3] {
    body_rates_for_flow_rates_with_trig(alpha.sin_cos(), beta.sin_cos(), rates)
}

/// [`body_rates_for_flow_rates`] with (sin α, cos α) and (sin β, cos β) given.
fn body_rates_for_flow_rates_with_trig(
    (sa, ca): (f64, f64),
    (sb, cb): (f64, f64),
    rates: [f64; 3],
) -> [f64; 3] {
    let [da, db, ds] = rates;
    // Stability-axis roll rate p = ω_x cos α + ω_z sin α and q = ω_x sin α − ω_z cos α.
    let p = ds * cb;
    let q = db;
    [p * ca + q * sa, da + sb * ds, p * sa - q * ca]
}

/// Body rates that give the flow-angle rates `rates` = (α̇, β̇, σ̇) at `angles` = (α, β, σ) along
/// the point-mass state `pm` with factors `eta`: the whole of eq. 2's flow-angle rows inverted
/// (the velocity-related terms subtracted, then eq. 27 inverted).
pub fn body_rates_for_angle_rates(
    vehicle: &Vehicle,
    eta: &crate::vehicle::CoeffFactors,
    pm: &[f64; 6],
    angles: [f64; 3],
    rates: [f64; 3],
) -> [f64; 3] {
    FlowDrive::new(vehicle, eta, pm).body_rates_for_angle_rates(vehicle, angles, rates)
}

/// What eq. 2 takes of the point-mass state and the lift model, besides the attitude and the
/// moments: the dynamic pressure times the reference area, e^(C_L3·V) of eq. 12's lift, the
/// factors, gravity, (sin γ, cos γ) and V.
///
/// Guidance and control evaluate eq. 2 several times a control period along one navigation
/// state (the command model four times, the attitude controller's inversion once); these terms
/// are the same in all of them, and their exponentials and sines are most of an evaluation's
/// cost, so the period computes them once. Each evaluation gives what [`attitude_rhs`] gives,
/// bit for bit.
#[derive(Debug, Clone, Copy)]
pub struct FlowDrive {
    aero: crate::vehicle::AeroTerms<f64>,
    eta: crate::vehicle::CoeffFactors,
    g_mps2: f64,
    sin_cos_gamma: (f64, f64),
}

impl FlowDrive {
    /// The terms along the point-mass state `pm` = (r, θ, φ, V, γ, ψ) with factors `eta`.
    pub fn new(vehicle: &Vehicle, eta: &crate::vehicle::CoeffFactors, pm: &[f64; 6]) -> Self {
        Self {
            aero: crate::vehicle::AeroTerms::new(vehicle, pm[0], pm[3]),
            eta: *eta,
            g_mps2: vehicle.earth.gravity(pm[0]),
            sin_cos_gamma: pm[4].sin_cos(),
        }
    }

    /// Lift at AOA `alpha_rad`, N (eqs. 3 and 12).
    #[inline]
    fn lift_n(&self, vehicle: &Vehicle, alpha_rad: f64) -> f64 {
        self.aero.lift_drag(vehicle, alpha_rad, &self.eta).0
    }

    /// Eq. 2's derivatives of the attitude `att` = (α, β, σ, ω_x, ω_y, ω_z) under the moments
    /// `moments_n_m`, with the flow angles' sines and cosines `trig` given (a caller that
    /// evaluates one attitude twice takes them once).
    #[inline]
    pub fn attitude_rhs_with_trig(
        &self,
        vehicle: &Vehicle,
        att: &[f64; 6],
        trig: &FlowAngleTrig<f64>,
        moments_n_m: &[f64; 3],
    ) -> [f64; 6] {
        attitude_rhs_with_trig(
            vehicle,
            att,
            trig,
            self.sin_cos_gamma,
            self.aero.v_mps,
            self.g_mps2,
            self.lift_n(vehicle, att[0]),
            moments_n_m,
        )
    }

    /// [`body_rates_for_angle_rates`] along these terms.
    pub fn body_rates_for_angle_rates(
        &self,
        vehicle: &Vehicle,
        angles: [f64; 3],
        rates: [f64; 3],
    ) -> [f64; 3] {
        let [alpha, beta, sigma] = angles;
        let trig = FlowAngleTrig::new(alpha, beta, sigma);
        let still = [alpha, beta, sigma, 0.0, 0.0, 0.0];
        let f = self.attitude_rhs_with_trig(vehicle, &still, &trig, &[0.0; 3]);
        body_rates_for_flow_rates_with_trig(
            trig.alpha,
            trig.beta,
            std::array::from_fn(|i| rates[i] - f[i]),
        )
    }
}

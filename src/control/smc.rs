//! Two-layer sliding-mode attitude control (eqs. 27–33).
//!
//! Layer 1 (eqs. 28–30): the flow-angle error S₀ = (α, β, σ) − (α_c, β_c, σ_c) is driven by the
//! exponential reaching law Ṡ₀ = −K₀₁S₀ − K₀₂ sat(S₀/Φ₀) through the body rates: eq. 27 inverted
//! gives the virtual rate command ω_c. Layer 2 (eqs. 31–33): S₁ = ω − ω_c with
//! Ṡ₁ = −K₁₁S₁ − K₁₂ sat(S₁/Φ₁) through Euler's equations gives the moment command.
//!
//! Two departures from the paper, both documented in docs/control.md:
//! - sign() is replaced by a boundary-layer saturation sat(S/Φ) against chattering (the
//!   switching gain would otherwise toggle the surfaces at the control rate);
//! - the velocity-related terms of eq. 2 that eq. 27 drops (the flow-angle rates due to lift and
//!   gravity turning the velocity vector, ≈ g/V ≈ 0.1°/s at entry) are kept, from the navigation
//!   state and the estimated lift: left out, they are a bias the weak first layer
//!   (K₀₁ = 0.012/s) can only hold at the cost of a large error. `flow_terms = false` restores
//!   the paper's form.

use crate::dynamics::attitude::{FlowDrive, body_rates_for_flow_rates};
use crate::guidance::AttitudeCommand;
use crate::vehicle::Vehicle;
use serde::{Deserialize, Serialize};

/// Gains of the two-layer SMC; defaults are the paper's section 4.2 values plus the boundary
/// layers chosen here.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SmcGains {
    /// K₀₁, 1/s (eq. 29).
    pub k01_per_s: f64,
    /// K₀₂, rad/s (eq. 29).
    pub k02_rad_s: f64,
    /// K₁₁, 1/s (eq. 32).
    pub k11_per_s: f64,
    /// K₁₂, rad/s² (eq. 32).
    pub k12_rad_s2: f64,
    /// Boundary layer Φ₀ of the flow-angle surface, deg.
    pub boundary_angle_deg: f64,
    /// Boundary layer Φ₁ of the body-rate surface, deg/s.
    pub boundary_rate_deg_s: f64,
    /// Keep eq. 2's velocity-related terms when inverting eq. 27.
    pub flow_terms: bool,
    /// Feed the command's body acceleration ω̇_c forward in eq. 33 (the paper sets it to zero).
    pub accel_feedforward: bool,
}

impl Default for SmcGains {
    fn default() -> Self {
        Self {
            k01_per_s: 0.012,
            k02_rad_s: 0.0015,
            k11_per_s: 13.0,
            k12_rad_s2: 0.001,
            boundary_angle_deg: 0.05,
            boundary_rate_deg_s: 0.05,
            flow_terms: true,
            accel_feedforward: true,
        }
    }
}

crate::input::bounded_settings!(SmcGains {
    k01_per_s: above(0.0, 1000.0, "eq. 29's reaching gain"),
    k02_rad_s: above(0.0, 1000.0, "eq. 29's switching gain"),
    k11_per_s: above(0.0, 1000.0, "eq. 32's reaching gain"),
    k12_rad_s2: above(0.0, 1000.0, "eq. 32's switching gain"),
    boundary_angle_deg: above(0.0, 90.0, "a flow-angle layer"),
    boundary_rate_deg_s: above(0.0, 1000.0, "a body-rate layer"),
});

/// sat(s/Φ): the boundary-layer replacement of sign(s).
#[inline]
fn sat(s: f64, phi: f64) -> f64 {
    (s / phi).clamp(-1.0, 1.0)
}

/// The controller (stateless: both layers are algebraic in the measured attitude).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingModeController {
    /// Gains.
    pub gains: SmcGains,
}

impl SlidingModeController {
    /// Moment command (M_x, M_y, M_z), N·m, eqs. 28–33, saturated at ±`moment_max_n_m`.
    ///
    /// `att` is the measured (α, β, σ, ω_x, ω_y, ω_z); `drive` eq. 2's terms along the
    /// navigation point-mass state with the coefficient estimates (for the lift in the
    /// velocity-related terms).
    pub fn moments(
        &self,
        vehicle: &Vehicle,
        drive: &FlowDrive,
        att: &[f64; 6],
        cmd: &AttitudeCommand,
        moment_max_n_m: [f64; 3],
    ) -> [f64; 3] {
        let g = &self.gains;
        let phi0 = g.boundary_angle_deg.to_radians();
        let phi1 = g.boundary_rate_deg_s.to_radians();
        // Layer 1: desired flow-angle rates (eq. 29), then body rates (eq. 30).
        let mut rates = [0.0; 3];
        for (i, r) in rates.iter_mut().enumerate() {
            let s0 = att[i] - cmd.angles_rad[i];
            *r = cmd.angle_rates_rad_s[i] - g.k01_per_s * s0 - g.k02_rad_s * sat(s0, phi0);
        }
        let w_c = if g.flow_terms {
            drive.body_rates_for_angle_rates(vehicle, [att[0], att[1], att[2]], rates)
        } else {
            body_rates_for_flow_rates(att[0], att[1], rates)
        };
        // Layer 2: desired body accelerations (eq. 32), then Euler's equations (eq. 33).
        let [ixx, iyy, izz] = vehicle.inertia_kg_m2();
        let w = [att[3], att[4], att[5]];
        let mut acc = [0.0; 3];
        for i in 0..3 {
            let s1 = w[i] - w_c[i];
            let ff = if g.accel_feedforward {
                cmd.body_accel_rad_s2[i]
            } else {
                0.0
            };
            acc[i] = ff - g.k11_per_s * s1 - g.k12_rad_s2 * sat(s1, phi1);
        }
        let m = [
            ixx * acc[0] + (izz - iyy) * w[1] * w[2],
            iyy * acc[1] + (ixx - izz) * w[0] * w[2],
            izz * acc[2] + (iyy - ixx) * w[0] * w[1],
        ];
        std::array::from_fn(|i| m[i].clamp(-moment_max_n_m[i], moment_max_n_m[i]))
    }
}

/// Deflection commands (rad) that give the moments `m_n_m` at dynamic pressure `q_pa` on a
/// healthy vehicle (eq. 3 inverted), clipped to the deflection limit.
pub fn deflection_commands(vehicle: &Vehicle, q_pa: f64, m_n_m: &[f64; 3]) -> [f64; 3] {
    let per_rad = vehicle.control_moments(q_pa, [1.0; 3], [1.0; 3]);
    let lim = vehicle.actuator.deflection_max_deg.to_radians();
    std::array::from_fn(|i| {
        if per_rad[i] > 0.0 {
            (m_n_m[i] / per_rad[i]).clamp(-lim, lim)
        } else {
            0.0
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_inversion_matches_eq_27() {
        // Forward eq. 27 of the inverted rates gives back the requested flow-angle rates.
        for &(a, b) in &[(0.2, 0.0), (0.5, 0.07), (-0.05, -0.08)] {
            let want = [0.01, -0.003, 0.02];
            let w = body_rates_for_flow_rates(a, b, want);
            let (sa, ca) = f64::sin_cos(a);
            let tb = f64::tan(b);
            let got = [
                w[1] - w[0] * ca * tb - w[2] * sa * tb,
                w[0] * sa - w[2] * ca,
                (w[0] * ca + w[2] * sa) / f64::cos(b),
            ];
            for i in 0..3 {
                assert!((got[i] - want[i]).abs() < 1e-15, "{got:?} vs {want:?}");
            }
        }
    }

    #[test]
    fn on_the_command_the_moment_is_the_commanded_one() {
        // With the vehicle exactly on a command produced by eq. 2 itself, both surfaces are
        // zero and the moment is I ω̇_c + ω × Iω: the feed-forward alone.
        let v = Vehicle::default();
        let eta = crate::vehicle::CoeffFactors::NOMINAL;
        let pm = [v.earth.radius_m + 50_000.0, 0.1, 0.2, 5000.0, -0.01, 1.4];
        let att = [0.3, 0.001, -0.5, 0.001, 0.002, -0.001];
        let m_g = [0.3, -1.0, 2.0];
        let mut cm = crate::guidance::CommandModel::new(att);
        cm.moment_n_m = m_g;
        let drive = FlowDrive::new(&v, &eta, &pm);
        let cmd = cm.command(&v, &drive);
        let smc = SlidingModeController {
            gains: SmcGains::default(),
        };
        let m = smc.moments(&v, &drive, &att, &cmd, [100.0; 3]);
        for i in 0..3 {
            assert!((m[i] - m_g[i]).abs() < 1e-9, "{m:?} vs {m_g:?}");
        }
    }

    #[test]
    fn allocation_inverts_the_moment_model() {
        let v = Vehicle::default();
        let q = 20_000.0;
        let m = [1.0, -3.0, 10.0];
        let d = deflection_commands(&v, q, &m);
        let back = v.control_moments(q, d, [1.0; 3]);
        for i in 0..3 {
            assert!((back[i] - m[i]).abs() < 1e-12);
        }
    }
}

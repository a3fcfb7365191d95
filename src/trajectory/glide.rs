//! The glide problems: the paper's re-entry trajectory problems (eqs. 7–10) on the 12-state
//! model with the three moments as controls: the offline maximum-cross-range problem
//! J_GPM1 = −φ(t_f) and the online terminal-miss problem J_GPM2 from an in-flight state with
//! estimated coefficient factors.
//!
//! Path constraints (eq. 5) are posed in logarithmic form, ln(Q/Q_max) ≤ 0 and so on: the
//! values are O(1), and ln Q and ln q are concave in (h, ln V), so their linearizations are
//! conservative. Flow-angle, body-rate and moment limits (eq. 7) are bounds on the states and
//! controls and therefore hold at every node.

use super::gpm::Solution;
use super::problem::{
    Boundary, Bounds, FinalTime, InitialGuess, OptimalControlProblem, ProblemSpec,
};
use crate::dynamics::idx;
use crate::dynamics::open_loop::{OpenLoopSettings, fly_constant_attitude};
use crate::dynamics::{EntryState, six_dof_rhs};
use crate::scalar::Real;
use crate::vehicle::{CoeffFactors, HEATING_K_Q, Vehicle};
use serde::{Deserialize, Serialize};

/// Which cost of eq. 10.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReentryCost {
    /// J_GPM1 = −φ(t_f): the largest final latitude (cross range for an eastward entry).
    MaxLatitude,
    /// J_GPM2 = (r − r_T)² + K_θ(θ − θ_T)² + K_φ(φ − φ_T)² with K_θ = (R0 cos φ_T)² and
    /// K_φ = R0², so that every term is a squared distance in m².
    TargetMiss {
        /// Target altitude, m.
        altitude_m: f64,
        /// Target longitude, deg.
        longitude_deg: f64,
        /// Target latitude, deg.
        latitude_deg: f64,
    },
}

impl ReentryCost {
    /// Distance of the state `x` from J_GPM2's target, m: the altitude difference and the
    /// great-circle distance at the target's radius; NaN for J_GPM1, which has no target.
    pub fn target_miss_m(&self, vehicle: &Vehicle, x: &[f64; 12]) -> f64 {
        let ReentryCost::TargetMiss {
            altitude_m,
            longitude_deg,
            latitude_deg,
        } = *self
        else {
            return f64::NAN;
        };
        let r_t = vehicle.earth.radius_m + altitude_m;
        let dh = x[idx::R] - r_t;
        let d = r_t
            * crate::dynamics::state::central_angle(
                x[idx::THETA],
                x[idx::PHI],
                longitude_deg.to_radians(),
                latitude_deg.to_radians(),
            );
        (dh * dh + d * d).sqrt()
    }
}

/// The re-entry optimal-control problem: 12 states, 3 moments.
#[derive(Debug, Clone, PartialEq)]
pub struct ReentryProblem {
    /// The vehicle as the planner believes it.
    pub vehicle: Vehicle,
    /// Coefficient factors η the planner uses (estimates, online).
    pub eta: CoeffFactors,
    /// The cost.
    pub cost: ReentryCost,
    /// Weight of the moment regularization ½·w·∫ Σ (M_i / M_i,max)² dt, in units of the cost
    /// per second. It removes the bang-bang arcs a control-affine problem would have, so the
    /// collocated moments are smooth enough to be flown; small enough not to move the optimum
    /// measurably.
    pub moment_weight: f64,
}

/// Distance unit of the terminal-miss cost, m: J_GPM2 is minimized in km².
const MISS_SCALE_M: f64 = 1000.0;

/// Norm of J_GPM2's Mayer residuals per metre of miss: J = ½‖r‖² = (miss / MISS_SCALE_M)².
pub(crate) const RESIDUAL_PER_MISS_M: f64 = std::f64::consts::SQRT_2 / MISS_SCALE_M;

impl ReentryProblem {
    fn moment_max(&self) -> [f64; 3] {
        self.vehicle.planning_moment_max_n_m()
    }
}

impl OptimalControlProblem<12, 3> for ReentryProblem {
    fn dynamics<T: Real>(&self, x: &[T; 12], u: &[T; 3], _t: T) -> [T; 12] {
        six_dof_rhs(&self.vehicle, x, u, &self.eta)
    }

    fn path_count(&self) -> usize {
        3
    }

    fn path_bounds(&self, _i: usize) -> (f64, f64) {
        (f64::NEG_INFINITY, 0.0)
    }

    fn path<T: Real>(&self, x: &[T; 12], _u: &[T; 3], _t: T, out: &mut [T]) {
        let v = &self.vehicle;
        let h = x[idx::R] - v.earth.radius_m;
        let ln_rho = h * (-1.0 / v.atmosphere.scale_height_m) + v.atmosphere.rho0_kg_m3.ln();
        let ln_v = x[idx::V].ln();
        let l = &v.limits;
        out[0] = ln_rho * 0.5 + ln_v * 3.15 + (HEATING_K_Q / l.heat_rate_max_w_m2).ln();
        let ln_q = ln_rho + ln_v * 2.0 + 0.5f64.ln();
        out[1] = ln_q - l.dynamic_pressure_max_pa.ln();
        let cl = v.aero.cl(x[idx::ALPHA], x[idx::V], &self.eta);
        let cd = v.aero.cd(x[idx::ALPHA], x[idx::V], &self.eta);
        let c = (cl * cl + cd * cd).sqrt();
        out[2] = ln_q + c.ln() + (v.s_ref_m2 / (v.mass_kg * v.earth.g0() * l.load_factor_max)).ln();
    }

    fn mayer<T: Real>(&self, _x0: &[T; 12], xf: &[T; 12], _tf: T) -> Option<T> {
        match self.cost {
            ReentryCost::MaxLatitude => Some(-xf[idx::PHI]),
            // The miss is least squares (the Mayer residuals).
            ReentryCost::TargetMiss { .. } => None,
        }
    }

    fn mayer_residual_count(&self) -> usize {
        match self.cost {
            ReentryCost::MaxLatitude => 0,
            ReentryCost::TargetMiss { .. } => 3,
        }
    }

    fn mayer_residuals<T: Real>(&self, xf: &[T; 12], _tf: T, out: &mut [T]) {
        if let ReentryCost::TargetMiss {
            altitude_m,
            longitude_deg,
            latitude_deg,
        } = self.cost
        {
            let r0 = self.vehicle.earth.radius_m;
            let phi_t = latitude_deg.to_radians();
            let k = RESIDUAL_PER_MISS_M;
            out[0] = (xf[idx::R] - (r0 + altitude_m)) * k;
            out[1] = (xf[idx::THETA] - longitude_deg.to_radians()) * (k * r0 * phi_t.cos());
            out[2] = (xf[idx::PHI] - phi_t) * (k * r0);
        }
    }

    fn lagrange_residual_count(&self) -> usize {
        if self.moment_weight > 0.0 { 3 } else { 0 }
    }

    fn lagrange_residuals<T: Real>(&self, _x: &[T; 12], u: &[T; 3], _t: T, out: &mut [T]) {
        let m = self.moment_max();
        let w = self.moment_weight.sqrt();
        for i in 0..3 {
            out[i] = u[i] * (w / m[i]);
        }
    }
}

/// Terminal conditions shared by both problems (the paper: 24 km, 760 m/s, −3° offline;
/// 760 m/s and −3° online, the altitude there being part of the target).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerminalConditions {
    /// Final altitude, m (offline problem only; the online problem aims at the target's).
    pub altitude_m: f64,
    /// Final speed, m/s.
    pub speed_mps: f64,
    /// Final flight-path angle, deg.
    pub flight_path_deg: f64,
}

impl Default for TerminalConditions {
    fn default() -> Self {
        Self {
            altitude_m: 24_000.0,
            speed_mps: 760.0,
            flight_path_deg: -3.0,
        }
    }
}

/// Bounds on the 12 states and 3 moments from the vehicle's limits, with generous box bounds
/// on the point-mass states (they only scale the problem; none of them is active).
pub fn reentry_bounds(vehicle: &Vehicle) -> (Bounds<12>, Bounds<3>) {
    let l = &vehicle.limits;
    let r0 = vehicle.earth.radius_m;
    let w = l.body_rate_max_deg_s.map(f64::to_radians);
    let deg = f64::to_radians;
    let states = Bounds {
        lower: [
            r0 + 10_000.0,
            deg(-180.0),
            deg(-85.0),
            300.0,
            deg(-45.0),
            deg(-180.0),
            deg(l.alpha_min_deg),
            -deg(l.beta_max_deg),
            -deg(l.bank_max_deg),
            -w[0],
            -w[1],
            -w[2],
        ],
        upper: [
            r0 + 90_000.0,
            deg(180.0),
            deg(85.0),
            8000.0,
            deg(30.0),
            deg(360.0),
            deg(l.alpha_max_deg),
            deg(l.beta_max_deg),
            deg(l.bank_max_deg),
            w[0],
            w[1],
            w[2],
        ],
    };
    (states, Bounds::symmetric(vehicle.planning_moment_max_n_m()))
}

/// State scales for the solver: half the bound ranges, except the sideslip, whose scale is
/// taken like the angle of attack's. The sideslip row of eq. 2 holds bilinear terms
/// (ω_x sin α − ω_z cos α) whose linearization error, measured on the narrow ±5° range,
/// would dominate the merit function and throttle every step.
pub fn reentry_scales(b: &Bounds<12>) -> [f64; 12] {
    let mut s: [f64; 12] = std::array::from_fn(|i| 0.5 * (b.upper[i] - b.lower[i]));
    s[idx::BETA] = s[idx::ALPHA];
    s
}

/// The offline problem J_GPM1 from `initial` (α and σ free at t0, β = 0 and body rates zero)
/// to the terminal altitude, speed and flight-path angle, final time free in [t_lo, t_hi].
pub fn offline_spec(
    vehicle: &Vehicle,
    initial: &EntryState,
    terminal: &TerminalConditions,
    final_time_bounds_s: (f64, f64),
) -> ProblemSpec<12, 3> {
    let (sb, cb) = reentry_bounds(vehicle);
    let x0 = initial.to_point_mass(vehicle);
    let mut spec = ProblemSpec::new(
        0.0,
        FinalTime::Free {
            lower: final_time_bounds_s.0,
            upper: final_time_bounds_s.1,
        },
    );
    spec.state_bounds = sb;
    spec.control_bounds = cb;
    for (bc, v) in spec.initial.iter_mut().zip(x0) {
        *bc = Boundary::Fixed(v);
    }
    spec.initial[7] = Boundary::Fixed(0.0);
    for i in 9..12 {
        spec.initial[i] = Boundary::Fixed(0.0);
    }
    spec.state_scale = Some(reentry_scales(&spec.state_bounds));
    spec.terminal[0] = Boundary::Fixed(vehicle.earth.radius_m + terminal.altitude_m);
    spec.terminal[3] = Boundary::Fixed(terminal.speed_mps);
    spec.terminal[4] = Boundary::Fixed(terminal.flight_path_deg.to_radians());
    spec
}

/// The online problem J_GPM2 from the full 12-state `x0` at time `t0_s` to the terminal speed
/// and flight-path angle, final time free in [t_lo, t_hi].
pub fn online_spec(
    vehicle: &Vehicle,
    t0_s: f64,
    x0: &[f64; 12],
    terminal: &TerminalConditions,
    final_time_bounds_s: (f64, f64),
) -> ProblemSpec<12, 3> {
    let (sb, cb) = reentry_bounds(vehicle);
    let mut spec = ProblemSpec::new(
        t0_s,
        FinalTime::Free {
            lower: final_time_bounds_s.0,
            upper: final_time_bounds_s.1,
        },
    );
    spec.state_bounds = sb;
    spec.control_bounds = cb;
    spec.state_scale = Some(reentry_scales(&spec.state_bounds));
    for (bc, v) in spec.initial.iter_mut().zip(x0) {
        *bc = Boundary::Fixed(*v);
    }
    spec.terminal[3] = Boundary::Fixed(terminal.speed_mps);
    spec.terminal[4] = Boundary::Fixed(terminal.flight_path_deg.to_radians());
    spec
}

/// Body rates that give the flow-angle rates (α̇, σ̇) with β = β̇ = 0 along a point-mass
/// state: eq. 2 inverted. With zero rates they hold the attitude (trim).
#[allow(clippy::too_many_arguments)]
pub fn body_rates_for(
    vehicle: &Vehicle,
    pm: &[f64; 6],
    alpha: f64,
    sigma: f64,
    alpha_dot: f64,
    sigma_dot: f64,
    eta: &CoeffFactors,
) -> [f64; 3] {
    crate::dynamics::attitude::body_rates_for_angle_rates(
        vehicle,
        eta,
        pm,
        [alpha, 0.0, sigma],
        [alpha_dot, 0.0, sigma_dot],
    )
}

/// An initial guess that does not need the answer: the point-mass model flown open loop at
/// constant α and σ from `initial` down to `final_altitude_m`, with trim body rates and zero
/// moments.
pub fn open_loop_guess(
    vehicle: &Vehicle,
    initial: &EntryState,
    eta: &CoeffFactors,
    alpha_rad: f64,
    sigma_rad: f64,
    final_altitude_m: f64,
) -> InitialGuess<12, 3> {
    let flight = fly_constant_attitude(
        vehicle,
        initial,
        eta,
        &OpenLoopSettings {
            alpha_rad,
            sigma_rad,
            dt_s: 1.0,
            final_altitude_m,
            max_time_s: 6000.0,
        },
    );
    let stride = (flight.history.len() / 400).max(1);
    let mut guess = InitialGuess {
        times_s: Vec::new(),
        states: Vec::new(),
        controls: Vec::new(),
    };
    for (k, (t, pm)) in flight.history.iter().enumerate() {
        if k % stride != 0 && k + 1 != flight.history.len() {
            continue;
        }
        let w = body_rates_for(vehicle, pm, alpha_rad, sigma_rad, 0.0, 0.0, eta);
        guess.times_s.push(*t);
        guess.states.push([
            pm[0], pm[1], pm[2], pm[3], pm[4], pm[5], alpha_rad, 0.0, sigma_rad, w[0], w[1], w[2],
        ]);
        guess.controls.push([0.0; 3]);
    }
    guess
}

/// A guess for a re-plan from time `t0_s`: `samples` + 1 evenly spaced samples of the given
/// reference from `t0_s` to its end.
pub fn guess_from_reference(
    reference: &Solution<12, 3>,
    t0_s: f64,
    samples: usize,
) -> InitialGuess<12, 3> {
    let n = samples.max(1);
    let span = reference.tf_s - t0_s;
    let times: Vec<f64> = (0..=n).map(|k| t0_s + span * k as f64 / n as f64).collect();
    InitialGuess {
        states: times.iter().map(|&t| reference.state_at(t)).collect(),
        controls: times.iter().map(|&t| reference.control_at(t)).collect(),
        times_s: times,
    }
}

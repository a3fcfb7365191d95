//! The paper's re-entry trajectory problems (eqs. 7–10) on the 12-state model with the three
//! moments as controls: the offline maximum-cross-range problem J_GPM1 = −φ(t_f) and the online
//! terminal-miss problem J_GPM2 from an in-flight state with estimated coefficient factors.
//!
//! Path constraints (eq. 5) are posed in logarithmic form, ln(Q/Q_max) ≤ 0 and so on: the
//! values are O(1), and ln Q and ln q are concave in (h, ln V), so their linearizations are
//! conservative. Flow-angle, body-rate and moment limits (eq. 7) are bounds on the states and
//! controls and therefore hold at every node.

use super::gpm::{Gpm, GpmError, ScpSettings, Solution};
use super::mesh::Mesh;
use super::problem::{
    Boundary, Bounds, FinalTime, InitialGuess, OptimalControlProblem, ProblemSpec,
};
use crate::config::Invalid;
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
        let dh = x[0] - r_t;
        let d = r_t
            * crate::dynamics::state::central_angle(
                x[1],
                x[2],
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
        let h = x[0] - v.earth.radius_m;
        let ln_rho = h * (-1.0 / v.atmosphere.scale_height_m) + v.atmosphere.rho0_kg_m3.ln();
        let ln_v = x[3].ln();
        let l = &v.limits;
        out[0] = ln_rho * 0.5 + ln_v * 3.15 + (HEATING_K_Q / l.heat_rate_max_w_m2).ln();
        let ln_q = ln_rho + ln_v * 2.0 + 0.5f64.ln();
        out[1] = ln_q - l.dynamic_pressure_max_pa.ln();
        let cl = v.aero.cl(x[6], x[3], &self.eta);
        let cd = v.aero.cd(x[6], x[3], &self.eta);
        let c = (cl * cl + cd * cd).sqrt();
        out[2] = ln_q + c.ln() + (v.s_ref_m2 / (v.mass_kg * v.earth.g0() * l.load_factor_max)).ln();
    }

    fn mayer<T: Real>(&self, _x0: &[T; 12], xf: &[T; 12], _tf: T) -> Option<T> {
        match self.cost {
            ReentryCost::MaxLatitude => Some(-xf[2]),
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
            let k = std::f64::consts::SQRT_2 / MISS_SCALE_M;
            out[0] = (xf[0] - (r0 + altitude_m)) * k;
            out[1] = (xf[1] - longitude_deg.to_radians()) * (k * r0 * phi_t.cos());
            out[2] = (xf[2] - phi_t) * (k * r0);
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
    s[7] = s[6];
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

/// The same mission on the point-mass model with α and σ as controls (the usual 3-DOF
/// formulation): an independent optimum that bounds the 12-state one from above (fewer
/// constraints: no rate or moment limits), and a source of initial guesses for it.
#[derive(Debug, Clone, PartialEq)]
pub struct PointMassProblem {
    /// The vehicle.
    pub vehicle: Vehicle,
    /// Coefficient factors.
    pub eta: CoeffFactors,
    /// The cost.
    pub cost: ReentryCost,
}

impl PointMassProblem {
    fn as_reentry(&self) -> ReentryProblem {
        ReentryProblem {
            vehicle: self.vehicle,
            eta: self.eta,
            cost: self.cost,
            moment_weight: 0.0,
        }
    }
}

impl OptimalControlProblem<6, 2> for PointMassProblem {
    fn dynamics<T: Real>(&self, x: &[T; 6], u: &[T; 2], _t: T) -> [T; 6] {
        crate::dynamics::point_mass_rhs(&self.vehicle, x, u[0], u[1], &self.eta)
    }
    fn path_count(&self) -> usize {
        3
    }
    fn path_bounds(&self, _i: usize) -> (f64, f64) {
        (f64::NEG_INFINITY, 0.0)
    }
    fn path<T: Real>(&self, x: &[T; 6], u: &[T; 2], t: T, out: &mut [T]) {
        let z = T::from(0.0);
        let x12 = [x[0], x[1], x[2], x[3], x[4], x[5], u[0], z, u[1], z, z, z];
        self.as_reentry().path(&x12, &[z; 3], t, out);
    }
    fn mayer<T: Real>(&self, _x0: &[T; 6], xf: &[T; 6], _tf: T) -> Option<T> {
        match self.cost {
            ReentryCost::MaxLatitude => Some(-xf[2]),
            ReentryCost::TargetMiss { .. } => None,
        }
    }
    fn mayer_residual_count(&self) -> usize {
        self.as_reentry().mayer_residual_count()
    }
    fn mayer_residuals<T: Real>(&self, xf: &[T; 6], tf: T, out: &mut [T]) {
        let z = T::from(0.0);
        let x12 = [xf[0], xf[1], xf[2], xf[3], xf[4], xf[5], z, z, z, z, z, z];
        self.as_reentry().mayer_residuals(&x12, tf, out);
    }
}

/// The 3-DOF version of a 12-state specification: the point-mass bounds and boundary
/// conditions, α and σ bounded by the flow-angle limits.
pub fn point_mass_spec(spec12: &ProblemSpec<12, 3>) -> ProblemSpec<6, 2> {
    let mut s = ProblemSpec::new(spec12.t0_s, spec12.final_time);
    s.state_bounds = Bounds {
        lower: std::array::from_fn(|i| spec12.state_bounds.lower[i]),
        upper: std::array::from_fn(|i| spec12.state_bounds.upper[i]),
    };
    s.control_bounds = Bounds {
        lower: [spec12.state_bounds.lower[6], spec12.state_bounds.lower[8]],
        upper: [spec12.state_bounds.upper[6], spec12.state_bounds.upper[8]],
    };
    s.initial = std::array::from_fn(|i| spec12.initial[i]);
    s.terminal = std::array::from_fn(|i| spec12.terminal[i]);
    s.cost_scale = spec12.cost_scale;
    s.path_recovery_s = spec12.path_recovery_s;
    s
}

/// A 12-state guess from a 3-DOF solution: its α(t), σ(t) with β = 0, body rates from eq. 2
/// inverted for the flow-angle rates of the α/σ histories, and moments from Euler's equations
/// for the rates' derivatives (all by differences on a fine grid), clipped to the bounds.
pub fn guess_from_point_mass(
    vehicle: &Vehicle,
    eta: &CoeffFactors,
    sol: &Solution<6, 2>,
    samples: usize,
) -> InitialGuess<12, 3> {
    let (t0, tf) = (sol.t0_s, sol.tf_s);
    let n = samples.max(10);
    let dt = (tf - t0) / n as f64;
    let times: Vec<f64> = (0..=n).map(|k| t0 + k as f64 * dt).collect();
    let au: Vec<[f64; 2]> = times.iter().map(|&t| sol.control_at(t)).collect();
    let pm: Vec<[f64; 6]> = times.iter().map(|&t| sol.state_at(t)).collect();
    let deriv = |k: usize, f: &dyn Fn(usize) -> f64| {
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n));
        (f(b) - f(a)) / (times[b] - times[a])
    };
    let (sb, cb) = reentry_bounds(vehicle);
    let rates: Vec<[f64; 3]> = (0..=n)
        .map(|k| {
            let [alpha, sigma] = au[k];
            let alpha_dot = deriv(k, &|i| au[i][0]);
            let sigma_dot = deriv(k, &|i| au[i][1]);
            let w = body_rates_for(vehicle, &pm[k], alpha, sigma, alpha_dot, sigma_dot, eta);
            std::array::from_fn(|i| w[i].clamp(sb.lower[9 + i], sb.upper[9 + i]))
        })
        .collect();
    let inertia = vehicle.inertia_kg_m2();
    let mut guess = InitialGuess {
        times_s: times.clone(),
        states: Vec::with_capacity(n + 1),
        controls: Vec::with_capacity(n + 1),
    };
    for k in 0..=n {
        let w = rates[k];
        let wd: [f64; 3] = std::array::from_fn(|i| deriv(k, &|j| rates[j][i]));
        let m = [
            inertia[0] * wd[0] + (inertia[2] - inertia[1]) * w[1] * w[2],
            inertia[1] * wd[1] + (inertia[0] - inertia[2]) * w[0] * w[2],
            inertia[2] * wd[2] + (inertia[1] - inertia[0]) * w[0] * w[1],
        ];
        let [alpha, sigma] = au[k];
        let p = pm[k];
        guess.states.push([
            p[0], p[1], p[2], p[3], p[4], p[5], alpha, 0.0, sigma, w[0], w[1], w[2],
        ]);
        guess.controls.push(std::array::from_fn(|i| {
            m[i].clamp(cb.lower[i], cb.upper[i])
        }));
    }
    guess
}

/// A 3-DOF guess from the open-loop flight (α, σ as controls).
pub fn point_mass_guess(guess12: &InitialGuess<12, 3>) -> InitialGuess<6, 2> {
    InitialGuess {
        times_s: guess12.times_s.clone(),
        states: guess12
            .states
            .iter()
            .map(|x| std::array::from_fn(|i| x[i]))
            .collect(),
        controls: guess12.states.iter().map(|x| [x[6], x[8]]).collect(),
    }
}

/// Most mesh segments a planner may be given (a subproblem's size grows with them).
pub const MAX_SEGMENTS: usize = 200;
/// Most collocation nodes a planner may be given (186 is the paper's offline count; a
/// subproblem of 2000 nodes already takes seconds).
pub const MAX_NODES: usize = 2000;

/// How the re-entry planner discretizes and solves (defaults measured in docs/trajectory.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerSettings {
    /// Mesh segments.
    pub segments: usize,
    /// Total Legendre–Gauss points over all segments.
    pub nodes: usize,
    /// Weight of the moment regularization (see [`ReentryProblem::moment_weight`]).
    pub moment_weight: f64,
    /// Initial trust-region weight of the 12-state solve (it starts from the 3-DOF optimum,
    /// which is close).
    pub trust_weight_12: f64,
    /// Ratio above which the trust region widens, 3-DOF stage ([`ScpSettings::expand_ratio`]:
    /// the 3-DOF solves converge in fewer iterations at 0.5, the 12-state ones at 0.75).
    pub expand_ratio_3dof: f64,
    /// The same for the 12-state stage.
    pub expand_ratio_12: f64,
    /// SQP iteration limit of each stage.
    pub max_iterations: usize,
    /// Legendre–Gauss points of the 3-DOF stage's mesh (same segments); 0: as many as the
    /// 12-state stage.
    pub nodes_3dof: usize,
    /// Accepted iterations over which the stall test watches the cost ([`ScpSettings::stall_window`]).
    pub stall_window: usize,
    /// Stop on the objective proper, the moment regularization aside, in the 12-state stage
    /// ([`ScpSettings::regularization_residuals`]).
    pub regularization_stop: bool,
    /// Converged once the merit improves by less than this (relative) over `stall_window`
    /// accepted iterations; the tail beyond it only polishes the moment regularization.
    pub cost_tolerance: f64,
    /// Largest scaled collocation defect of a converged solution (1e-5 of a state's range:
    /// 0.4 m of altitude, 0.04 m/s, 2e-4° of α).
    pub defect_tolerance: f64,
    /// Second-order corrections: off here, where per-row penalties already keep steps long and
    /// the extra QP solves cost more time than the iterations they save (measured: online
    /// 8.4 s with, 6.3 s without; offline 10.1 s and 9.2 s).
    pub second_order_correction: bool,
    /// Final-time bounds, s from the start of the problem.
    pub final_time_min_s: f64,
    /// Upper final-time bound, s.
    pub final_time_max_s: f64,
    /// Margin kept inside the heating-rate limit, as a fraction of it (0.05: plan to 95 % of
    /// Q_max). A reference that rides a limit leaves the tracking loop no room: a dispersed
    /// flight slightly below it is over the limit.
    pub heat_rate_margin: f64,
    /// Margin inside the dynamic-pressure limit, fraction of it.
    pub dynamic_pressure_margin: f64,
    /// Margin inside the load-factor limit, fraction of it.
    pub load_factor_margin: f64,
    /// Recovery window of the path limits, s ([`ProblemSpec::path_recovery_s`]): an online
    /// replan may start at or beyond a limit (the flight computer cannot undo the present), so
    /// the limits are elastic for this long after its start and hard after it.
    pub recovery_s: f64,
    /// Penalty weight of the excess within the recovery window
    /// ([`ScpSettings::recovery_weight`]).
    pub recovery_weight: f64,
    /// Length of a first mesh segment of its own at the start, s (0: none): a replan starts
    /// from a measured attitude and body rates that the first seconds must bring onto the
    /// plan, a transient that the first point of a 110 s segment (4 s after the start) skips.
    pub start_segment_s: f64,
    /// Gauss points of that first segment (on top of `nodes`).
    pub start_segment_nodes: usize,
    /// Hessian of the Lagrangian in the subproblems ([`ScpSettings::exact_hessian`]).
    pub exact_hessian: bool,
    /// Gap and feasibility tolerance of each convex subproblem ([`ScpSettings::qp_tolerance`]).
    pub qp_tolerance: f64,
    /// Residual at which each KKT solve stops its iterative refinement
    /// ([`ScpSettings::qp_refinement_tolerance`]).
    pub qp_refinement_tolerance: f64,
    /// A replan whose seed already ends within this distance of the target, m (a previous
    /// replan's reference: an event replan) skips the 3-DOF stage and seeds the 12-state stage
    /// from it ([`Stages::TwelveStateOnly`]); 0: always both stages.
    pub reseed_miss_m: f64,
    /// Wall-time budget of a whole plan (both stages), s; ∞: none. A finite budget makes the
    /// result depend on the machine when it binds.
    pub time_limit_s: f64,
    /// Accepted iterations after which an infeasible solve whose merit is flat stops as
    /// `stalled` ([`ScpSettings::stall_after`]); 0: never.
    pub stall_after: usize,
}

impl PlannerSettings {
    /// The offline problem: 20 segments, 186 nodes (the paper's count).
    pub fn offline() -> Self {
        Self {
            segments: 20,
            nodes: 186,
            moment_weight: 1e-3,
            trust_weight_12: 1e-3,
            expand_ratio_3dof: 0.5,
            expand_ratio_12: 0.75,
            max_iterations: 100,
            regularization_stop: true,
            stall_window: 3,
            nodes_3dof: 0,
            cost_tolerance: 1e-5,
            defect_tolerance: 1e-5,
            second_order_correction: false,
            final_time_min_s: 1000.0,
            final_time_max_s: 4000.0,
            heat_rate_margin: 0.0,
            dynamic_pressure_margin: 0.0,
            load_factor_margin: 0.0,
            recovery_s: 0.0,
            recovery_weight: 1e-3,
            start_segment_s: 0.0,
            start_segment_nodes: 4,
            qp_tolerance: 1e-8,
            qp_refinement_tolerance: 1e-10,
            reseed_miss_m: 0.0,
            exact_hessian: true,
            time_limit_s: f64::INFINITY,
            stall_after: 0,
        }
    }

    /// The online problem: 89 nodes (the paper's count) on 15 segments, the 3-DOF stage on 45.
    /// J_GPM2 is flat once the target is reached (every trajectory through it is optimal) and
    /// the moment regularization only picks one of them, so the 12-state stage starts with a
    /// wide trust region (weight 1, which keeps it near the 3-DOF optimum) and stops when it
    /// is feasible and the miss has not moved over one accepted iteration (2: 0.66 s median
    /// over 137 dispersed replans, 1: 0.44 s, every one converged, largest miss 3.3 m).
    /// Shorter segments make each subproblem cheaper (its factorization grows with the cube of
    /// the points per segment). A replan may start beyond a path limit: the limits are elastic
    /// for its first 60 s (the dispersed replans recover within 20–42 s). It gives up after
    /// 40 SQP iterations a stage, after 16 accepted infeasible ones with a flat merit
    /// (`stalled`) or after 8 s (`time_limit`), whichever comes first: the switch window is
    /// 10 s. Measured in docs/trajectory.md.
    pub fn online() -> Self {
        Self {
            segments: 15,
            nodes: 89,
            nodes_3dof: 45,
            trust_weight_12: 1.0,
            stall_window: 1,
            max_iterations: 40,
            recovery_s: 60.0,
            time_limit_s: 8.0,
            stall_after: 16,
            reseed_miss_m: 1000.0,
            ..Self::offline()
        }
    }

    /// The mesh.
    pub fn mesh(&self) -> Mesh {
        Mesh::uniform_total(self.segments, self.nodes)
    }

    /// The meshes of the 12-state and the 3-DOF stage for a problem expected to last
    /// `duration_s`: uniform, behind the start segment when there is one.
    pub fn meshes(&self, duration_s: f64) -> (Mesh, Mesh) {
        let n3 = if self.nodes_3dof > 0 {
            self.nodes_3dof
        } else {
            self.nodes
        };
        let (m12, m3) = (self.mesh(), Mesh::uniform_total(self.segments, n3));
        let f = self.start_segment_s / duration_s;
        if self.start_segment_s > 0.0 && f > 0.0 && f < 0.5 / self.segments as f64 {
            (
                m12.with_start_segment(f, self.start_segment_nodes),
                m3.with_start_segment(f, self.start_segment_nodes),
            )
        } else {
            (m12, m3)
        }
    }

    /// `vehicle` with its heating, dynamic-pressure and load-factor limits reduced by the
    /// margins: the vehicle as the planner poses its path constraints.
    pub fn with_path_margins(&self, vehicle: &Vehicle) -> Vehicle {
        let mut v = *vehicle;
        let l = &mut v.limits;
        l.heat_rate_max_w_m2 *= 1.0 - self.heat_rate_margin;
        l.dynamic_pressure_max_pa *= 1.0 - self.dynamic_pressure_margin;
        l.load_factor_max *= 1.0 - self.load_factor_margin;
        v
    }

    /// Check every field: finite, in range, bounded sizes.
    pub fn validate(&self) -> Result<(), Invalid> {
        let bad = |k: &str, why: &str| Err(Invalid::new(k, why));
        if self.segments == 0 || self.segments > MAX_SEGMENTS {
            return bad("segments", &format!("must lie within 1…{MAX_SEGMENTS}"));
        }
        if self.nodes < self.segments || self.nodes > MAX_NODES {
            return bad(
                "nodes",
                &format!("needs at least one node per segment and at most {MAX_NODES} in all"),
            );
        }
        if self.nodes_3dof != 0 && (self.nodes_3dof < self.segments || self.nodes_3dof > MAX_NODES)
        {
            return bad(
                "nodes_3dof",
                &format!("0, or at least one node per segment and at most {MAX_NODES}"),
            );
        }
        if self.start_segment_nodes == 0 || self.start_segment_nodes > 50 {
            return bad("start_segment_nodes", "must lie within 1…50");
        }
        if self.max_iterations == 0 || self.max_iterations > 1000 {
            return bad("max_iterations", "must lie within 1…1000");
        }
        if self.stall_window == 0 || self.stall_window > 100 {
            return bad("stall_window", "must lie within 1…100");
        }
        if self.stall_after == 1 || self.stall_after > 1000 {
            return bad("stall_after", "must be 0 (never) or lie within 2…1000");
        }
        for (k, v, lo, hi) in [
            ("moment_weight", self.moment_weight, 0.0, 1e3),
            ("trust_weight_12", self.trust_weight_12, 1e-9, 1e6),
            ("expand_ratio_3dof", self.expand_ratio_3dof, 0.25, 1.0),
            ("expand_ratio_12", self.expand_ratio_12, 0.25, 1.0),
            ("cost_tolerance", self.cost_tolerance, 1e-12, 1.0),
            ("defect_tolerance", self.defect_tolerance, 1e-12, 1.0),
            ("heat_rate_margin", self.heat_rate_margin, 0.0, 0.5),
            (
                "dynamic_pressure_margin",
                self.dynamic_pressure_margin,
                0.0,
                0.5,
            ),
            ("load_factor_margin", self.load_factor_margin, 0.0, 0.5),
            ("recovery_s", self.recovery_s, 0.0, 600.0),
            ("recovery_weight", self.recovery_weight, 1e-6, 1e2),
            ("start_segment_s", self.start_segment_s, 0.0, 600.0),
            ("reseed_miss_m", self.reseed_miss_m, 0.0, 1e6),
            ("qp_tolerance", self.qp_tolerance, 1e-12, 1e-3),
            (
                "qp_refinement_tolerance",
                self.qp_refinement_tolerance,
                1e-15,
                1e-6,
            ),
        ] {
            if !(v >= lo && v <= hi) {
                return bad(k, &format!("must lie within {lo}…{hi}"));
            }
        }
        if self.time_limit_s.is_nan() || self.time_limit_s <= 0.0 {
            return bad("time_limit_s", "must be > 0 (inf: no budget)");
        }
        if !(self.final_time_min_s > 0.0
            && self.final_time_max_s > self.final_time_min_s
            && self.final_time_max_s <= 20_000.0)
        {
            return bad(
                "final_time_min_s",
                "need 0 < final_time_min_s < final_time_max_s ≤ 20000",
            );
        }
        Ok(())
    }
}

impl Default for PlannerSettings {
    fn default() -> Self {
        Self::offline()
    }
}

/// A planned reference: the 12-state solution and the 3-DOF optimum it started from.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The 3-DOF optimum (α, σ as controls); `None` when the 12-state stage was seeded from
    /// the guess directly ([`Stages::TwelveStateOnly`]).
    pub point_mass: Option<Solution<6, 2>>,
    /// The 12-state reference with moments as controls.
    pub reference: Solution<12, 3>,
    /// Total wall time of both stages, s.
    pub wall_s: f64,
}

impl Plan {
    /// SQP iterations of both stages.
    pub fn iterations(&self) -> usize {
        self.point_mass.as_ref().map_or(0, |p| p.iterations) + self.reference.iterations
    }
}

/// Which stages a plan runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stages {
    /// The 3-DOF problem from the guess's point-mass states, α and σ, then the 12-state
    /// problem from the 3-DOF optimum: for a guess that is not a solution of this problem
    /// (an open-loop flight, a reference to another target).
    Both,
    /// The 12-state problem from the guess itself: for a guess that is already a 12-state
    /// solution to the same target (a previous replan's reference), which the 3-DOF optimum
    /// would only replace by a worse seed.
    TwelveStateOnly,
}

/// Solve a re-entry problem in two stages: the 3-DOF problem from `guess` (its α, σ and
/// point-mass states are used), then the 12-state problem from the 3-DOF optimum.
pub fn plan(
    problem: &ReentryProblem,
    spec: &ProblemSpec<12, 3>,
    guess: &InitialGuess<12, 3>,
    settings: &PlannerSettings,
) -> Result<Plan, GpmError> {
    plan_stages(problem, spec, guess, settings, Stages::Both)
}

/// [`plan`] with a choice of [`Stages`].
pub fn plan_stages(
    problem: &ReentryProblem,
    spec: &ProblemSpec<12, 3>,
    guess: &InitialGuess<12, 3>,
    settings: &PlannerSettings,
    stages: Stages,
) -> Result<Plan, GpmError> {
    let start = std::time::Instant::now();
    let (mesh, mesh3) = settings.meshes(guess.final_time_s() - spec.t0_s);
    let mut problem = problem.clone();
    problem.vehicle = settings.with_path_margins(&problem.vehicle);
    let mut spec = spec.clone();
    spec.path_recovery_s = spec.path_recovery_s.max(settings.recovery_s);
    let scp = ScpSettings {
        max_iterations: settings.max_iterations,
        cost_tolerance: settings.cost_tolerance,
        defect_tolerance: settings.defect_tolerance,
        second_order_correction: settings.second_order_correction,
        expand_ratio: settings.expand_ratio_3dof,
        stall_window: settings.stall_window,
        stall_after: settings.stall_after,
        time_limit_s: settings.time_limit_s,
        recovery_weight: settings.recovery_weight,
        qp_tolerance: settings.qp_tolerance,
        qp_refinement_tolerance: settings.qp_refinement_tolerance,
        exact_hessian: settings.exact_hessian,
        ..ScpSettings::default()
    };
    let (point_mass, guess12) = match stages {
        Stages::Both => {
            let pm = PointMassProblem {
                vehicle: problem.vehicle,
                eta: problem.eta,
                cost: problem.cost,
            };
            let spec3 = point_mass_spec(&spec);
            let point_mass =
                Gpm::new(&spec3, &mesh3, scp)?.solve(&pm, &spec3, &point_mass_guess(guess))?;
            let guess12 = guess_from_point_mass(&problem.vehicle, &problem.eta, &point_mass, 600);
            (Some(point_mass), guess12)
        }
        Stages::TwelveStateOnly => (None, guess.clone()),
    };
    problem.moment_weight = settings.moment_weight;
    // The 12-state stage gets what is left of the budget (at least a little, so that it
    // reports its own status rather than none).
    let left_s = (settings.time_limit_s - start.elapsed().as_secs_f64()).max(1e-3);
    let reference = Gpm::new(
        &spec,
        &mesh,
        ScpSettings {
            trust_weight: settings.trust_weight_12,
            expand_ratio: settings.expand_ratio_12,
            regularization_residuals: settings.regularization_stop,
            time_limit_s: left_s,
            ..scp
        },
    )?
    .solve(&problem, &spec, &guess12)?;
    Ok(Plan {
        point_mass,
        reference,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// The paper's offline problem as the tests and benches pose it: J_GPM1 from the paper's
/// initial state with the nominal vehicle, its specification, the open-loop guess (α = 18°,
/// σ = −40°) and the offline planner settings.
pub fn paper_offline() -> (
    ReentryProblem,
    ProblemSpec<12, 3>,
    InitialGuess<12, 3>,
    PlannerSettings,
) {
    let vehicle = Vehicle::default();
    let eta = CoeffFactors::NOMINAL;
    let initial = EntryState::default();
    let settings = PlannerSettings::offline();
    let spec = offline_spec(
        &vehicle,
        &initial,
        &TerminalConditions::default(),
        (settings.final_time_min_s, settings.final_time_max_s),
    );
    let guess = open_loop_guess(
        &vehicle,
        &initial,
        &eta,
        18f64.to_radians(),
        -40f64.to_radians(),
        24_000.0,
    );
    let problem = ReentryProblem {
        vehicle,
        eta,
        cost: ReentryCost::MaxLatitude,
        moment_weight: settings.moment_weight,
    };
    (problem, spec, guess, settings)
}

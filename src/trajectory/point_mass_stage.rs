//! The first planning stage: the same mission on the point-mass model with α and σ as
//! controls (the usual 3-DOF formulation), its problem specification, and the conversions of
//! guesses between it and the 12-state problem.

use super::glide::{ReentryCost, ReentryProblem, body_rates_for, reentry_bounds};
use super::gpm::Solution;
use super::problem::{Bounds, InitialGuess, OptimalControlProblem, ProblemSpec};
use crate::dynamics::idx;
use crate::scalar::Real;
use crate::vehicle::{CoeffFactors, Vehicle};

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
        // The flow angles of the 3-DOF controls (α, σ), no sideslip, no body rates.
        let x12 = idx::join(x, &[u[0], z, u[1], z, z, z]);
        self.as_reentry().path(&x12, &[z; 3], t, out);
    }
    fn mayer<T: Real>(&self, _x0: &[T; 6], xf: &[T; 6], _tf: T) -> Option<T> {
        match self.cost {
            ReentryCost::MaxLatitude => Some(-xf[idx::PHI]),
            ReentryCost::TargetMiss { .. } => None,
        }
    }
    fn mayer_residual_count(&self) -> usize {
        self.as_reentry().mayer_residual_count()
    }
    fn mayer_residuals<T: Real>(&self, xf: &[T; 6], tf: T, out: &mut [T]) {
        let z = T::from(0.0);
        let x12 = idx::join(xf, &[z; 6]);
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
        controls: guess12
            .states
            .iter()
            .map(|x| [x[idx::ALPHA], x[idx::SIGMA]])
            .collect(),
    }
}

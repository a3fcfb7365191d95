//! The coefficient estimator of eqs. 11–18: a 12-state UKF on (r, θ, φ, V, γ, ψ, η_D0, η_D1,
//! η_D2, η_L0, η_L1, η_L2) with inputs (α, σ), β = 0, random-constant factors (eq. 13) and
//! navigation measurements (r, θ, φ, V) (eqs. 16–18), discretized by RK4 at the filter rate.

use super::ukf::{NIS_GATE_4DOF, SigmaParams, Ukf, UkfError};
use crate::dynamics::idx;
use crate::dynamics::point_mass::{PointMassTerms, point_mass_rhs_with_forces};
use crate::sensors::Measurement;
use crate::vehicle::{AeroTerms, CoeffFactors, Vehicle};
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Where the coefficient factors (η_D0, η_D1, η_D2, η_L0, η_L1, η_L2) sit in the filter's 12
/// states, after the point-mass state (r, θ, φ, V, γ, ψ) at 0…5. Not the 6-DOF's layout
/// (`dynamics::idx`), where 6…11 are the attitude and rates.
pub const FACTORS: std::ops::Range<usize> = 6..12;

/// Process noise of the point-mass states per filter step, the floor that keeps P positive
/// definite: the model is the truth's up to the hold of α and σ over a step and round-off.
/// Position, m² (1 cm; θ and φ take it over r²).
const POSITION_NOISE_M2: f64 = 1e-4;
/// Speed, (m/s)² (1 mm/s).
const SPEED_NOISE_M2_S2: f64 = 1e-6;
/// Flight-path angle and heading, rad² (1 µrad).
const FLOW_ANGLE_NOISE_RAD2: f64 = 1e-12;

/// Filter settings; the defaults are those of a GNSS-aided inertial navigation system.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorSettings {
    /// Filter rate, Hz.
    pub rate_hz: f64,
    /// Measurement noise of each position axis (radius, east, north), 1σ, m.
    pub position_sigma_m: f64,
    /// Measurement noise of the speed, 1σ, m/s.
    pub speed_sigma_mps: f64,
    /// Initial 1σ of every coefficient factor.
    pub factor_sigma0: f64,
    /// Random walk of the factors, 1σ per √s (eq. 13 says constant; a little process noise
    /// keeps the filter from becoming overconfident).
    pub factor_walk_per_sqrt_s: f64,
    /// Initial 1σ of γ and ψ, deg (they are not measured).
    pub angle_sigma0_deg: f64,
    /// Sigma-point spread α of the Merwe scaled points.
    pub sigma_alpha: f64,
    /// Innovation gate on the normalized innovation squared (χ², 4 d.o.f.).
    pub nis_gate: f64,
}

impl Default for EstimatorSettings {
    fn default() -> Self {
        Self {
            rate_hz: 10.0,
            position_sigma_m: 10.0,
            speed_sigma_mps: 0.1,
            factor_sigma0: 0.3,
            factor_walk_per_sqrt_s: 1e-4,
            angle_sigma0_deg: 0.1,
            sigma_alpha: 0.5,
            nis_gate: NIS_GATE_4DOF,
        }
    }
}

impl EstimatorSettings {
    /// Filter step, s.
    pub fn dt_s(&self) -> f64 {
        1.0 / self.rate_hz
    }
}

crate::input::bounded_settings!(EstimatorSettings {
    rate_hz: above(0.0, 1000.0, "it must also divide the control rate"),
    position_sigma_m: above(0.0, 1000.0, "a navigation fix, not a guess"),
    speed_sigma_mps: above(0.0, 100.0, "a navigation fix, not a guess"),
    factor_sigma0: above(0.0, 1.0, "a factor's prior lies around 1"),
    factor_walk_per_sqrt_s: closed(0.0, 0.1, "eq. 13: the factors are constant"),
    angle_sigma0_deg: above(0.0, 10.0, "γ and ψ start from the navigation state"),
    sigma_alpha: above(0.0, 1.0, "the Merwe points' spread"),
    nis_gate: above(0.0, 1000.0, "a χ² gate of 4 d.o.f."),
});

/// The filter's inputs at one instant: AOA α and bank σ, rad, with sin σ and cos σ taken once
/// for all sigma points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowInput {
    /// AOA α, rad.
    pub alpha_rad: f64,
    /// (sin σ, cos σ).
    pub sin_cos_sigma: (f64, f64),
}

impl FlowInput {
    /// The input at AOA `alpha_rad` and bank `sigma_rad`.
    pub fn new(alpha_rad: f64, sigma_rad: f64) -> Self {
        Self {
            alpha_rad,
            sin_cos_sigma: sigma_rad.sin_cos(),
        }
    }
}

/// Outcome of one filter step.
#[derive(Debug, Clone, PartialEq)]
pub enum StepOutcome {
    /// Predicted and updated.
    Updated {
        /// Normalized innovation squared.
        nis: f64,
    },
    /// Predicted only (no measurement given).
    Predicted,
    /// Predicted; the measurement was refused (outlier or numerical trouble), state kept.
    Rejected(UkfError),
}

/// Eq. 16's measurement matrix: the first four states (r, θ, φ, V), H = [I₄ 0].
const MEASURED: SMatrix<f64, 4, 12> = {
    let mut h = [[0.0; 4]; 12];
    let mut i = 0;
    while i < 4 {
        h[i][i] = 1.0;
        i += 1;
    }
    SMatrix::from_array_storage(nalgebra::ArrayStorage(h))
};

/// The coefficient estimator.
#[derive(Debug, Clone)]
pub struct CoefficientEstimator {
    ukf: Ukf<12, 4>,
    vehicle: Vehicle,
    settings: EstimatorSettings,
    /// Filter time, s.
    pub t_s: f64,
    rejected: usize,
}

impl CoefficientEstimator {
    /// Start at time `t0_s` from the first measurement, with γ and ψ from navigation and all
    /// factors at the nominal value 1.
    pub fn new(
        vehicle: &Vehicle,
        settings: &EstimatorSettings,
        t0_s: f64,
        z0: &Measurement,
        gamma_rad: f64,
        psi_rad: f64,
    ) -> Self {
        let s = settings;
        let r = z0[0];
        let (sr, sth, sph) = (
            s.position_sigma_m,
            s.position_sigma_m / (r * z0[2].cos()),
            s.position_sigma_m / r,
        );
        let ang = s.angle_sigma0_deg.to_radians();
        let mut x0 = SVector::<f64, 12>::zeros();
        x0.fixed_rows_mut::<4>(0).copy_from(&SVector::from(*z0));
        x0[4] = gamma_rad;
        x0[5] = psi_rad;
        for i in FACTORS {
            x0[i] = 1.0;
        }
        let mut p0 = SVector::<f64, 12>::zeros();
        p0.fixed_rows_mut::<6>(0).copy_from(&SVector::from([
            sr * sr,
            sth * sth,
            sph * sph,
            s.speed_sigma_mps.powi(2),
            ang * ang,
            ang * ang,
        ]));
        for i in FACTORS {
            p0[i] = s.factor_sigma0.powi(2);
        }
        // Process noise: the point-mass floor, and the factors' slow walk.
        let dt = s.dt_s();
        let mut q = SVector::<f64, 12>::zeros();
        q.fixed_rows_mut::<6>(0).copy_from(&SVector::from([
            POSITION_NOISE_M2,
            POSITION_NOISE_M2 / (r * r),
            POSITION_NOISE_M2 / (r * r),
            SPEED_NOISE_M2_S2,
            FLOW_ANGLE_NOISE_RAD2,
            FLOW_ANGLE_NOISE_RAD2,
        ]));
        for i in FACTORS {
            q[i] = s.factor_walk_per_sqrt_s.powi(2) * dt;
        }
        let rm = SMatrix::<f64, 4, 4>::from_diagonal(&SVector::from([
            sr * sr,
            sth * sth,
            sph * sph,
            s.speed_sigma_mps.powi(2),
        ]));
        let mut ukf = Ukf::new(
            x0,
            SMatrix::from_diagonal(&p0),
            SMatrix::from_diagonal(&q),
            rm,
            SigmaParams {
                alpha: s.sigma_alpha,
                ..SigmaParams::default()
            },
        );
        ukf.nis_gate = s.nis_gate;
        Self {
            ukf,
            vehicle: *vehicle,
            settings: *settings,
            t_s: t0_s,
            rejected: 0,
        }
    }

    /// One filter period: predict over dt with (α, σ) held (eq. 15), then update with `z`
    /// (eqs. 16–18) if given. A refused update leaves the predicted state.
    pub fn step(
        &mut self,
        alpha_rad: f64,
        sigma_rad: f64,
        z: Option<&Measurement>,
    ) -> Result<StepOutcome, UkfError> {
        let held = FlowInput::new(alpha_rad, sigma_rad);
        self.step_between(held, held, z)
    }

    /// One filter period whose inputs were measured at both of its ends: the prediction's
    /// first Heun stage takes (α, σ) at the start, the second at the end (the trapezoidal
    /// rule). A hold of the start values lags the truth by half a period, and during a bank
    /// sweep of 4 °/s that lag is a systematic error of the lift's vertical component the
    /// filter reads as a coefficient error; the end values are measured before the update,
    /// so nothing here looks ahead.
    pub fn step_between(
        &mut self,
        start: FlowInput,
        end: FlowInput,
        z: Option<&Measurement>,
    ) -> Result<StepOutcome, UkfError> {
        let dt = self.settings.dt_s();
        let v = self.vehicle;
        self.ukf
            .predict_batch(|pts| transition_sigma_points(&v, pts, start, end, dt))?;
        self.t_s += dt;
        let Some(z) = z else {
            return Ok(StepOutcome::Predicted);
        };
        let zv = SVector::from(*z);
        match self.ukf.update_linear(&zv, &MEASURED) {
            Ok(info) => Ok(StepOutcome::Updated { nis: info.nis }),
            Err(e) => {
                self.rejected += 1;
                Ok(StepOutcome::Rejected(e))
            }
        }
    }

    /// Estimated factors η.
    pub fn factors(&self) -> CoeffFactors {
        CoeffFactors::from_array(std::array::from_fn(|i| self.ukf.x[FACTORS.start + i]))
    }

    /// 1σ of the estimated factors.
    pub fn factor_std(&self) -> [f64; 6] {
        let s = self.ukf.std_dev();
        std::array::from_fn(|i| s[FACTORS.start + i])
    }

    /// Covariance of the estimated factors (in [`CoeffFactors::to_array`]'s order).
    pub fn factor_covariance(&self) -> [[f64; 6]; 6] {
        std::array::from_fn(|i| {
            std::array::from_fn(|j| self.ukf.p[(FACTORS.start + i, FACTORS.start + j)])
        })
    }

    /// Estimated point-mass state (r, θ, φ, V, γ, ψ).
    pub fn state(&self) -> [f64; 6] {
        std::array::from_fn(|i| self.ukf.x[i])
    }

    /// 1σ of the estimated point-mass state.
    pub fn state_std(&self) -> [f64; 6] {
        let s = self.ukf.std_dev();
        std::array::from_fn(|i| s[i])
    }

    /// Estimated (C_L, C_D) at `alpha_rad` and the estimated speed.
    pub fn coefficients(&self, alpha_rad: f64) -> (f64, f64) {
        let eta = self.factors();
        let v = self.ukf.x[idx::V];
        (
            self.vehicle.aero.cl(alpha_rad, v, &eta),
            self.vehicle.aero.cd(alpha_rad, v, &eta),
        )
    }

    /// Number of refused measurements so far.
    pub fn rejected(&self) -> usize {
        self.rejected
    }

    /// The underlying filter (for inspection and tests).
    pub fn filter(&self) -> &Ukf<12, 4> {
        &self.ukf
    }

    /// Mutable access to the underlying filter (tests force bad covariances through it).
    pub fn filter_mut(&mut self) -> &mut Ukf<12, 4> {
        &mut self.ukf
    }
}

/// F_UKF of eq. 15: one Heun (second-order Runge–Kutta) step of the point-mass model with the
/// state's factors, α and σ held; the factors are constant (eq. 13).
///
/// Heun rather than RK4: the 25 sigma-point propagations are most of a filter period's cost
/// and of a closed-loop run's, and over a 0.1 s period the point-mass motion (time scales of
/// 100 s and more) makes Heun's truncation error about 4e-7 m in radius and 5e-9 m/s in
/// speed (measured against RK4 in the test below), far under the process noise.
pub fn transition(
    vehicle: &Vehicle,
    x: &SVector<f64, 12>,
    alpha: f64,
    sigma: f64,
    dt: f64,
) -> SVector<f64, 12> {
    transition_held(vehicle, x, alpha, sigma.sin_cos(), dt)
}

/// [`transition`] with sin σ and cos σ given: σ is held over the period and shared by all
/// sigma points, so the filter takes its sine and cosine once.
fn transition_held(
    vehicle: &Vehicle,
    x: &SVector<f64, 12>,
    alpha: f64,
    sin_cos_sigma: (f64, f64),
    dt: f64,
) -> SVector<f64, 12> {
    let eta = CoeffFactors::from_array(std::array::from_fn(|i| x[FACTORS.start + i]));
    let s0 = SVector::<f64, 6>::from_fn(|i, _| x[i]);
    let f = |_t: f64, s: &SVector<f64, 6>| {
        let (l, d) = vehicle.lift_drag(s[idx::R], s[idx::V], alpha, &eta);
        SVector::from(point_mass_rhs_with_forces(
            vehicle,
            &(*s).into(),
            l,
            d,
            sin_cos_sigma,
        ))
    };
    let k1 = f(0.0, &s0);
    let k2 = f(dt, &(s0 + k1 * dt));
    let s1 = s0 + (k1 + k2) * (0.5 * dt);
    let mut out = *x;
    out.fixed_rows_mut::<6>(0).copy_from(&s1);
    out
}

/// What one evaluation of eq. 1 with eq. 12's forces needs of the point-mass state, whatever
/// the factors.
#[derive(Debug, Clone, Copy)]
struct StageTerms {
    kin: PointMassTerms<f64>,
    aero: AeroTerms<f64>,
}

impl StageTerms {
    fn new(vehicle: &Vehicle, s: &[f64; 6]) -> Self {
        Self {
            kin: PointMassTerms::new(vehicle, s),
            aero: AeroTerms::new(vehicle, s[idx::R], s[idx::V]),
        }
    }

    /// The terms at `s`, a small step from `from` whose terms these are, by addition
    /// theorems instead of library calls (most of a sigma point's cost); `None` when the
    /// step is too large for the series.
    fn shifted(&self, vehicle: &Vehicle, from: &[f64; 6], s: &[f64; 6]) -> Option<Self> {
        Some(Self {
            kin: self.kin.shifted(vehicle, from, s)?,
            aero: self
                .aero
                .shifted(vehicle, s[idx::R] - from[idx::R], s[idx::V])?,
        })
    }

    /// Eq. 1 with eq. 12's lift and drag for the factors `eta`.
    fn rhs(
        &self,
        vehicle: &Vehicle,
        alpha: f64,
        eta: &CoeffFactors,
        sin_cos_sigma: (f64, f64),
    ) -> SVector<f64, 6> {
        let (l, d) = self.aero.lift_drag(vehicle, alpha, eta);
        SVector::from(self.kin.rhs(vehicle, l, d, sin_cos_sigma))
    }
}

/// [`transition`] applied to a whole sigma-point set in place, sharing what the points have
/// in common: the first Heun stage's state-dependent terms are computed once, at the mean,
/// and serve as they are every point whose point-mass part equals the mean's (the 12 points
/// that move a factor only: the Cholesky factor is lower triangular); the other points' by
/// addition theorems from the mean's, and every second stage's from its first. Equal to
/// [`transition`] point by point to rounding (test below).
fn transition_sigma_points(
    vehicle: &Vehicle,
    pts: &mut [SVector<f64, 12>],
    start: FlowInput,
    end: FlowInput,
    dt: f64,
) {
    let Some(first) = pts.first() else {
        return;
    };
    let s_mean: [f64; 6] = std::array::from_fn(|i| first[i]);
    let terms_mean = StageTerms::new(vehicle, &s_mean);
    for x in pts.iter_mut() {
        let eta = CoeffFactors::from_array(std::array::from_fn(|i| x[FACTORS.start + i]));
        let s0: [f64; 6] = std::array::from_fn(|i| x[i]);
        // A point that moves the point-mass state lies within a few σ of the mean: its
        // terms follow from the mean's by the addition theorems too.
        let t1 = if s0 == s_mean {
            terms_mean
        } else {
            terms_mean
                .shifted(vehicle, &s_mean, &s0)
                .unwrap_or_else(|| StageTerms::new(vehicle, &s0))
        };
        let k1 = t1.rhs(vehicle, start.alpha_rad, &eta, start.sin_cos_sigma);
        let s_mid: [f64; 6] = std::array::from_fn(|i| s0[i] + k1[i] * dt);
        let t2 = t1
            .shifted(vehicle, &s0, &s_mid)
            .unwrap_or_else(|| StageTerms::new(vehicle, &s_mid));
        let k2 = t2.rhs(vehicle, end.alpha_rad, &eta, end.sin_cos_sigma);
        for i in 0..6 {
            x[i] = s0[i] + (k1[i] + k2[i]) * (0.5 * dt);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{EntryState, point_mass_rhs, rk4_step};

    /// The paper's entry state as a filter state with every factor at `factor`.
    fn entry_filter_state(v: &Vehicle, factor: f64) -> ([f64; 6], SVector<f64, 12>) {
        let pm = EntryState::default().to_point_mass(v);
        let x = SVector::<f64, 12>::from_fn(|i, _| if i < 6 { pm[i] } else { factor });
        (pm, x)
    }

    #[test]
    fn heun_transition_matches_rk4_over_a_filter_period() {
        let v = Vehicle::default();
        let (pm, x) = entry_filter_state(&v, 1.05);
        let (alpha, sigma, dt) = (0.3, -0.6, 0.1);
        let heun = transition(&v, &x, alpha, sigma, dt);
        let eta = CoeffFactors::from_array([1.05; 6]);
        let mut f = |_t: f64, s: &SVector<f64, 6>| {
            SVector::from(point_mass_rhs(&v, &(*s).into(), alpha, sigma, &eta))
        };
        let rk4 = rk4_step(&mut f, 0.0, &SVector::<f64, 6>::from_fn(|i, _| pm[i]), dt);
        let dr = (heun[0] - rk4[0]).abs();
        let dpos = pm[0] * ((heun[1] - rk4[1]).abs() + (heun[2] - rk4[2]).abs());
        let dv = (heun[3] - rk4[3]).abs();
        assert!(
            dr < 1e-6 && dpos < 1e-6 && dv < 1e-7,
            "{dr:e} {dpos:e} {dv:e}"
        );
        eprintln!(
            "Heun vs RK4 over 0.1 s: radius {dr:.1e} m, position {dpos:.1e} m, speed {dv:.1e} m/s"
        );
    }

    /// Over one filter period of a bank sweep (σ from −50° at 4 °/s, α falling 0.6 °/s, as
    /// in the dispersed flights' reversals), the trapezoidal inputs of
    /// [`CoefficientEstimator::step_between`] against the truth integrated finely with the
    /// angles varying linearly: the hold of the start values errs in γ by the lift's lag, the
    /// end-point inputs by two orders less (in speed, by the α hold, three).
    #[test]
    fn end_point_inputs_follow_a_bank_sweep_that_a_hold_lags() {
        let v = Vehicle::default();
        let (pm, x) = entry_filter_state(&v, 1.0);
        let eta = CoeffFactors::default();
        let dt = 0.1;
        let (alpha0, alpha_rate) = (20f64.to_radians(), -0.6f64.to_radians());
        let (sigma0, sigma_rate) = ((-50f64).to_radians(), 4f64.to_radians());
        let angles = |t: f64| (alpha0 + alpha_rate * t, sigma0 + sigma_rate * t);
        let mut truth = SVector::<f64, 6>::from_fn(|i, _| pm[i]);
        let sub = 200;
        let h = dt / sub as f64;
        for j in 0..sub {
            let mut f = |t: f64, s: &SVector<f64, 6>| {
                let (a, sg) = angles(t);
                SVector::from(point_mass_rhs(&v, &(*s).into(), a, sg, &eta))
            };
            truth = rk4_step(&mut f, j as f64 * h, &truth, h);
        }
        let (a0, s0) = angles(0.0);
        let (a1, s1) = angles(dt);
        let (start, end) = (FlowInput::new(a0, s0), FlowInput::new(a1, s1));
        let mut held = vec![x];
        transition_sigma_points(&v, &mut held, start, start, dt);
        let mut trapezoid = vec![x];
        transition_sigma_points(&v, &mut trapezoid, start, end, dt);
        let gamma_err = |p: &SVector<f64, 12>| (p[4] - truth[4]).abs();
        let speed_err = |p: &SVector<f64, 12>| (p[3] - truth[3]).abs();
        let (g_held, g_trap) = (gamma_err(&held[0]), gamma_err(&trapezoid[0]));
        let (v_held, v_trap) = (speed_err(&held[0]), speed_err(&trapezoid[0]));
        eprintln!(
            "γ error held {g_held:.2e} rad, trapezoid {g_trap:.2e} rad; speed error held {v_held:.2e} m/s, trapezoid {v_trap:.2e} m/s"
        );
        // Measured: held 6.5e-8 rad and 3.0e-4 m/s, end points 2.7e-10 rad and 1.2e-7 m/s.
        assert!(
            g_held > 3e-8 && v_held > 1e-4,
            "the hold's lag is physical: {g_held:e}, {v_held:e}"
        );
        // To first order the hold misses ∫₀ᵈᵗ (∂ẋ/∂α·α̇ + ∂ẋ/∂σ·σ̇) t dt = (…)·dt²/2, with
        // the partial derivatives of eq. 1 by central differences at the start.
        let first_order = |i: usize| {
            let f = |a: f64, sg: f64| point_mass_rhs(&v, &pm, a, sg, &eta)[i];
            let h = 1e-6;
            let d_alpha = (f(a0 + h, s0) - f(a0 - h, s0)) / (2.0 * h);
            let d_sigma = (f(a0, s0 + h) - f(a0, s0 - h)) / (2.0 * h);
            (d_alpha * alpha_rate + d_sigma * sigma_rate).abs() * dt * dt / 2.0
        };
        let (g_pred, v_pred) = (first_order(4), first_order(3));
        eprintln!("first-order hold error: γ {g_pred:.2e} rad, speed {v_pred:.2e} m/s");
        assert!(
            (g_held / g_pred - 1.0).abs() < 0.2,
            "{g_held:e} vs {g_pred:e}"
        );
        assert!(
            (v_held / v_pred - 1.0).abs() < 0.2,
            "{v_held:e} vs {v_pred:e}"
        );
        assert!(g_trap < 0.01 * g_held, "{g_trap:e} vs {g_held:e}");
        assert!(v_trap < 0.01 * v_held, "{v_trap:e} vs {v_held:e}");
    }

    /// The batch transition (shared first stage, second stage by addition theorems) against
    /// the plain per-point Heun step, on the sigma points of the filter's initial covariance
    /// (every point's terms carried from the mean's) and of that covariance widened a
    /// hundredfold, at the filter period and at a 20 s step whose increments are too large
    /// for the series (the fallback paths).
    #[test]
    fn sigma_point_batch_equals_the_pointwise_transition() {
        let v = Vehicle::default();
        let pm = EntryState::default().to_point_mass(&v);
        let z0 = [pm[0], pm[1], pm[2], pm[3]];
        let est =
            CoefficientEstimator::new(&v, &EstimatorSettings::default(), 0.0, &z0, pm[4], pm[5]);
        let mut x = est.filter().x;
        for (i, e) in [1.1, 0.9, 1.2, 0.8, 1.05, 0.95].iter().enumerate() {
            x[FACTORS.start + i] = *e;
        }
        for widen in [1.0, 100.0] {
            let p = est.filter().p * widen;
            let l = (p * 12.0).cholesky().expect("positive definite").l();
            let mut pts = vec![x];
            for sign in [1.0, -1.0] {
                for i in 0..12 {
                    pts.push(x + l.column(i) * sign);
                }
            }
            let (alpha, sigma) = (0.3, -0.6f64);
            for dt in [0.1, 20.0] {
                let mut batch = pts.clone();
                let held = FlowInput::new(alpha, sigma);
                transition_sigma_points(&v, &mut batch, held, held, dt);
                for (k, (b, p0)) in batch.iter().zip(&pts).enumerate() {
                    let one = transition(&v, p0, alpha, sigma, dt);
                    let scale = [one[0], 1.0, 1.0, one[3], 1.0, 1.0];
                    for i in 0..12 {
                        let tol = if i < 6 { 4e-15 * scale[i] } else { 0.0 };
                        assert!(
                            (b[i] - one[i]).abs() <= tol,
                            "dt {dt}, point {k}, state {i}: {} vs {}",
                            b[i],
                            one[i]
                        );
                    }
                }
            }
        }
    }
}

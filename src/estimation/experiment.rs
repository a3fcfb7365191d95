//! The estimator on its own: a truth flight open loop along a given α/σ schedule with noisy
//! navigation measurements, and the filter's estimate history.

use super::coefficients::{CoefficientEstimator, EstimatorSettings, StepOutcome};
use crate::dynamics::idx;
use crate::dynamics::{EntryState, point_mass_rhs, rk4_step};
use crate::sensors::{Measurement, navigation_measurement};
use crate::vehicle::{CoeffFactors, Vehicle};
use nalgebra::SVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A smooth α/σ schedule: α = α0 + a·sin(2πt/Tα), σ = σ0 + b·sin(2πt/Tσ), held constant over
/// each filter period (the inputs both the truth and the filter use). The default is a glide
/// like the paper's early flight: α near 15° with a gentle 1° modulation, the bank swinging
/// between −50° and −10°.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Schedule {
    /// Mean AOA, deg.
    pub alpha_mean_deg: f64,
    /// AOA amplitude, deg.
    pub alpha_amplitude_deg: f64,
    /// AOA period, s.
    pub alpha_period_s: f64,
    /// Mean bank, deg.
    pub bank_mean_deg: f64,
    /// Bank amplitude, deg.
    pub bank_amplitude_deg: f64,
    /// Bank period, s.
    pub bank_period_s: f64,
}

impl Default for Schedule {
    fn default() -> Self {
        Self {
            alpha_mean_deg: 15.0,
            alpha_amplitude_deg: 1.0,
            alpha_period_s: 60.0,
            bank_mean_deg: -30.0,
            bank_amplitude_deg: 20.0,
            bank_period_s: 60.0,
        }
    }
}

impl Schedule {
    /// (α, σ) in rad at time `t_s`.
    pub fn at(&self, t_s: f64) -> (f64, f64) {
        let tau = std::f64::consts::TAU;
        (
            (self.alpha_mean_deg
                + self.alpha_amplitude_deg * (tau * t_s / self.alpha_period_s).sin())
            .to_radians(),
            (self.bank_mean_deg + self.bank_amplitude_deg * (tau * t_s / self.bank_period_s).sin())
                .to_radians(),
        )
    }
}

/// One row of the estimate history.
#[derive(Debug, Clone, PartialEq)]
pub struct EstimateRecord {
    /// Time, s.
    pub t_s: f64,
    /// AOA flown over the period that ended here, rad.
    pub alpha_rad: f64,
    /// Estimated factors [η_D0, η_D1, η_D2, η_L0, η_L1, η_L2].
    pub eta: [f64; 6],
    /// Their 1σ.
    pub eta_std: [f64; 6],
    /// Estimated C_L and C_D at the current α and V.
    pub cl_est: f64,
    /// Estimated C_D.
    pub cd_est: f64,
    /// True C_L and C_D there.
    pub cl_true: f64,
    /// True C_D.
    pub cd_true: f64,
    /// Position error of the estimate (radius, east, north combined), m.
    pub position_error_m: f64,
    /// Speed error of the estimate, m/s.
    pub speed_error_mps: f64,
    /// Normalized innovation squared of the update (NaN if none).
    pub nis: f64,
    /// Whether the measurement was refused.
    pub rejected: bool,
}

impl EstimateRecord {
    /// Relative C_L error, %.
    pub fn cl_error_pct(&self) -> f64 {
        100.0 * (self.cl_est - self.cl_true).abs() / self.cl_true.abs()
    }

    /// Relative C_D error, %.
    pub fn cd_error_pct(&self) -> f64 {
        100.0 * (self.cd_est - self.cd_true).abs() / self.cd_true.abs()
    }
}

/// Settings of the open-loop estimation experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// The vehicle (the filter's model and, with `truth_eta`, the truth).
    pub vehicle: Vehicle,
    /// The truth's coefficient factors.
    pub truth_eta: CoeffFactors,
    /// Initial state.
    pub initial: EntryState,
    /// α/σ schedule.
    pub schedule: Schedule,
    /// Filter settings (rate and measurement noise also drive the simulated navigation).
    pub estimator: EstimatorSettings,
    /// Flight duration, s.
    pub duration_s: f64,
    /// Seed of the measurement noise.
    pub seed: u64,
    /// Times (s) at which the measurement is replaced by an outlier 1 km off in radius.
    pub outliers_at_s: Vec<f64>,
}

impl Experiment {
    /// The paper's coefficient-error case: C_D +10 % (η_D0 = η_D1 = η_D2 = 1.1) and
    /// C_L0 −20 % (η_L0 = 0.8), from the paper's initial state, for 150 s.
    pub fn paper_case(seed: u64) -> Self {
        Self {
            vehicle: Vehicle::default(),
            truth_eta: CoeffFactors::PAPER_ERRORS,
            initial: EntryState::default(),
            schedule: Schedule::default(),
            estimator: EstimatorSettings::default(),
            duration_s: 150.0,
            seed,
            outliers_at_s: Vec::new(),
        }
    }

    /// Fly and filter; one record per filter period.
    pub fn run(&self) -> Vec<EstimateRecord> {
        let v = &self.vehicle;
        let dt = self.estimator.dt_s();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let sp = self.estimator.position_sigma_m;
        let sv = self.estimator.speed_sigma_mps;
        let noise = |x: &[f64; 6], rng: &mut ChaCha8Rng| -> Measurement {
            navigation_measurement(x, sp, sv, rng)
        };
        let mut truth = self.initial.to_point_mass(v);
        let z0 = noise(&truth, &mut rng);
        let mut est = CoefficientEstimator::new(
            v,
            &self.estimator,
            0.0,
            &z0,
            truth[idx::GAMMA],
            truth[idx::PSI],
        );
        let steps = (self.duration_s / dt).round() as usize;
        let sub = 10;
        let mut out = Vec::with_capacity(steps);
        for k in 0..steps {
            let t0 = k as f64 * dt;
            let (alpha, sigma) = self.schedule.at(t0);
            // Truth: ten RK4 sub-steps per filter period with the same held inputs.
            let h = dt / sub as f64;
            for _ in 0..sub {
                truth = rk4(v, &truth, alpha, sigma, &self.truth_eta, h);
            }
            let t1 = t0 + dt;
            let mut z = noise(&truth, &mut rng);
            if self
                .outliers_at_s
                .iter()
                .any(|&to| (to - t1).abs() < 0.5 * dt)
            {
                z[0] += 1000.0;
            }
            let outcome = est.step(alpha, sigma, Some(&z));
            let (nis, rejected) = match outcome {
                Ok(StepOutcome::Updated { nis }) => (nis, false),
                Ok(StepOutcome::Predicted) => (f64::NAN, false),
                Ok(StepOutcome::Rejected(_)) | Err(_) => (f64::NAN, true),
            };
            let (cl_est, cd_est) = est.coefficients(alpha);
            let s = est.state();
            let dpos = ((s[idx::R] - truth[idx::R]).powi(2)
                + (truth[idx::R] * truth[idx::PHI].cos() * (s[idx::THETA] - truth[idx::THETA]))
                    .powi(2)
                + (truth[idx::R] * (s[idx::PHI] - truth[idx::PHI])).powi(2))
            .sqrt();
            out.push(EstimateRecord {
                t_s: t1,
                alpha_rad: alpha,
                eta: est.factors().to_array(),
                eta_std: est.factor_std(),
                cl_est,
                cd_est,
                cl_true: v.aero.cl(alpha, truth[idx::V], &self.truth_eta),
                cd_true: v.aero.cd(alpha, truth[idx::V], &self.truth_eta),
                position_error_m: dpos,
                speed_error_mps: (s[idx::V] - truth[idx::V]).abs(),
                nis,
                rejected,
            });
        }
        out
    }
}

/// One RK4 step of the point-mass model with held inputs.
fn rk4(v: &Vehicle, x: &[f64; 6], a: f64, s: f64, eta: &CoeffFactors, h: f64) -> [f64; 6] {
    let mut f =
        |_t: f64, x: &SVector<f64, 6>| SVector::from(point_mass_rhs(v, &(*x).into(), a, s, eta));
    rk4_step(&mut f, 0.0, &SVector::from(*x), h).into()
}

/// The estimate history as a table (columns documented in docs/estimation.md).
pub fn history_table(rec: &[EstimateRecord]) -> crate::results::Table {
    let col = |f: &dyn Fn(&EstimateRecord) -> f64| rec.iter().map(f).collect::<Vec<f64>>();
    let mut t = crate::results::Table::default();
    t.f64("t_s", col(&|r| r.t_s));
    t.f64("alpha_deg", col(&|r| r.alpha_rad.to_degrees()));
    for (i, name) in CoeffFactors::NAMES.iter().enumerate() {
        t.f64(name, col(&|r| r.eta[i]));
        t.f64(&format!("{name}_std"), col(&|r| r.eta_std[i]));
    }
    t.f64("cl_est", col(&|r| r.cl_est));
    t.f64("cl_true", col(&|r| r.cl_true));
    t.f64("cd_est", col(&|r| r.cd_est));
    t.f64("cd_true", col(&|r| r.cd_true));
    t.f64("cl_error_pct", col(&|r| r.cl_error_pct()));
    t.f64("cd_error_pct", col(&|r| r.cd_error_pct()));
    t.f64("position_error_m", col(&|r| r.position_error_m));
    t.f64("speed_error_mps", col(&|r| r.speed_error_mps));
    t.f64("nis", col(&|r| r.nis));
    t.bool("rejected", rec.iter().map(|r| r.rejected).collect());
    t
}

/// What the paper reads off an estimate history (section 4.3): the C_L and C_D errors at
/// given times, and the worst of each once the filter has settled.
#[derive(Debug, Clone, PartialEq)]
pub struct EstimateSummary {
    /// (t, C_L error %, C_D error %) at each asked time the history has a sample at.
    pub at: Vec<(f64, f64, f64)>,
    /// The settling time the worst errors are taken after, s.
    pub settled_s: f64,
    /// Largest |C_L error| after `settled_s`, %.
    pub worst_cl_pct: f64,
    /// Largest |C_D error| after `settled_s`, %.
    pub worst_cd_pct: f64,
}

/// The paper's figures of `rec`: the errors at `at_s` and the worst after `settled_s` (the
/// paper: at 70 s and 100 s, worst after 70 s).
pub fn summarize(rec: &[EstimateRecord], settled_s: f64, at_s: &[f64]) -> EstimateSummary {
    let (worst_cl_pct, worst_cd_pct) = rec
        .iter()
        .filter(|r| r.t_s >= settled_s)
        .fold((0.0f64, 0.0f64), |a, r| {
            (a.0.max(r.cl_error_pct()), a.1.max(r.cd_error_pct()))
        });
    let at = at_s
        .iter()
        .filter_map(|&t| {
            // Samples lie on the filter's period: a time within rounding of one is that one.
            rec.iter()
                .find(|r| (r.t_s - t).abs() < 1e-6)
                .map(|r| (t, r.cl_error_pct(), r.cd_error_pct()))
        })
        .collect();
    EstimateSummary {
        at,
        settled_s,
        worst_cl_pct,
        worst_cd_pct,
    }
}

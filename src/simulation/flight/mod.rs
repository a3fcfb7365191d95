//! One closed-loop flight (the paper's Figure 1): truth 6-DOF model with its own coefficients
//! and second-order actuators, noisy navigation and attitude sensors, the UKF, LQR guidance
//! with its command model, the sliding-mode attitude controller, and online replanning.
//!
//! Timing: the truth and the SMC advance with the control period; guidance and the UKF run on
//! whole multiples of it. Sensor values are sampled at the start of each control period and
//! every command is held over it (zero-order hold), as on a flight computer. A replan is solved
//! synchronously, but the flight computer is taken to have spent its wall time on it: the new
//! reference becomes usable `wall_s` after the state it started from.

use super::TICK_S;
use super::config::FlightConfig;
use super::gains::{Gains, SharedGains, gains_for};
use super::limits::CommandLimits;
use super::outcome::{
    FlightOutcome, FlightStatus, History, ReplanRecord, RunningStats, TerminalErrors, error_pct,
};
use super::replanning::policy::{Pending, ReplanPolicy};
use super::replanning::target_miss_m;
use crate::control::{SlidingModeController, deflection_commands};
use crate::dynamics::attitude::FlowDrive;
use crate::dynamics::{SecondOrderActuator, SixDofTerms, idx, rk4_step};
use crate::estimation::CoefficientEstimator;
use crate::estimation::coefficients::FlowInput;
use crate::guidance::{CommandModel, PathGuard, wrap_pi};
use crate::input::Validate;
use crate::sensors::navigation_measurement;
use crate::trajectory::Solution;
use crate::vehicle::{CoeffFactors, Vehicle, altitude_m, dynamic_pressure_pa};
use nalgebra::SVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

mod guide;

/// The reference being flown, the factors it was planned with and its gains.
struct Active {
    reference: Solution<12, 3>,
    eta: CoeffFactors,
    gains: Gains,
    /// The record of the replan that produced it (None: the mission's reference).
    record: Option<usize>,
}

/// Truth state: the 12 states of eq. 9 then (δ, δ̇) of the three actuators.
type Truth = SVector<f64, 18>;

/// The layout of [`Truth`]: the 6-DOF's 12 states (`dynamics::idx`) at 0…11, then actuator j's
/// deflection δ_j (rad) at [`slot::deflection`] and its rate δ̇_j (rad/s) right after it.
mod slot {
    /// States of the 6-DOF part, 0…11.
    pub const SIX_DOF: usize = 12;

    /// Actuator `j`'s deflection (j = 0, 1, 2: x, y, z axis).
    pub const fn deflection(j: usize) -> usize {
        SIX_DOF + 2 * j
    }

    /// Actuator `j`'s deflection rate.
    pub const fn rate(j: usize) -> usize {
        deflection(j) + 1
    }

    /// The three deflections of `s`, rad.
    pub fn deflections(s: &super::Truth) -> [f64; 3] {
        std::array::from_fn(|j| s[deflection(j)])
    }
}

/// Fly `config` along `reference` (planned with the factors `reference_eta`) to the end of the
/// active reference, or until the vehicle leaves the flight envelope.
///
/// The configuration is validated first; a run that fails in flight (non-finite state,
/// envelope exit, guidance that cannot compute a gain) returns a [`FlightOutcome`] whose
/// status says so.
pub fn fly(
    config: &FlightConfig,
    reference: &Solution<12, 3>,
    reference_eta: &CoeffFactors,
) -> Result<FlightOutcome, crate::input::Invalid> {
    fly_shared(config, reference, reference_eta, None)
}

/// [`fly`] with the offline reference's gain table computed beforehand (a campaign computes it
/// once for all its runs); a table that does not fit the flight is not used.
pub fn fly_shared(
    config: &FlightConfig,
    reference: &Solution<12, 3>,
    reference_eta: &CoeffFactors,
    shared: Option<&SharedGains>,
) -> Result<FlightOutcome, crate::input::Invalid> {
    config.validate()?;
    Ok(Loop::new(config).run(reference, reference_eta, shared))
}

struct Loop<'a> {
    cfg: &'a FlightConfig,
    v: Vehicle,
    truth: Vehicle,
    act: SecondOrderActuator,
    smc: SlidingModeController,
    dt: f64,
    guidance_every: usize,
    filter_every: usize,
    history_every: usize,
    nav_rng: ChaCha8Rng,
    att_rng: ChaCha8Rng,
}

impl<'a> Loop<'a> {
    fn new(cfg: &'a FlightConfig) -> Self {
        let dt = 1.0 / cfg.rates.control_hz;
        let ratio = |hz: f64| (cfg.rates.control_hz / hz).round() as usize;
        let mut nav_rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        nav_rng.set_stream(1);
        let mut att_rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        att_rng.set_stream(2);
        Self {
            cfg,
            v: cfg.vehicle,
            truth: cfg.truth_vehicle(),
            act: SecondOrderActuator::from_params(&cfg.vehicle.actuator),
            smc: SlidingModeController { gains: cfg.control },
            dt,
            guidance_every: ratio(cfg.rates.guidance_hz),
            filter_every: ratio(cfg.estimator.rate_hz),
            history_every: if cfg.history_hz > 0.0 {
                ratio(cfg.history_hz.min(cfg.rates.control_hz)).max(1)
            } else {
                0
            },
            nav_rng,
            att_rng,
        }
    }

    fn measure_attitude(&mut self, x: &Truth) -> [f64; 6] {
        self.cfg
            .attitude_sensor
            .measure(x.as_slice(), &mut self.att_rng)
    }

    /// One control period of the truth with deflection commands held.
    fn step_truth(&self, x: &Truth, cmd: &[f64; 3], eff: [f64; 3], h: f64) -> Truth {
        let v = &self.truth;
        let eta = &self.cfg.truth_eta;
        let act = &self.act;
        // The first stage's transcendental terms carry to the other three (a step moves the
        // angles by milliradians) by addition theorems: most of a step's cost otherwise.
        let mut first: Option<([f64; 12], SixDofTerms<f64>)> = None;
        let mut f = |_t: f64, s: &Truth| -> Truth {
            let xs: [f64; 12] = std::array::from_fn(|i| s[i]);
            let terms = match &first {
                Some((x0, t0)) => t0
                    .shifted(v, x0, &xs)
                    .unwrap_or_else(|| SixDofTerms::new(v, &xs)),
                None => {
                    let t0 = SixDofTerms::new(v, &xs);
                    first = Some((xs, t0));
                    t0
                }
            };
            let m = v.control_moments(terms.dynamic_pressure_pa(), slot::deflections(s), eff);
            let d = terms.rhs(v, &xs, &m, eta);
            let mut out = Truth::zeros();
            for i in 0..slot::SIX_DOF {
                out[i] = d[i];
            }
            for j in 0..3 {
                let a = act.derivative([s[slot::deflection(j)], s[slot::rate(j)]], cmd[j]);
                out[slot::deflection(j)] = a[0];
                out[slot::rate(j)] = a[1];
            }
            out
        };
        let mut next = rk4_step(&mut f, 0.0, x, h);
        for j in 0..3 {
            let c = act.clamp_state([next[slot::deflection(j)], next[slot::rate(j)]]);
            next[slot::deflection(j)] = c[0];
            next[slot::rate(j)] = c[1];
        }
        next
    }

    fn effectiveness(&self, t: f64) -> [f64; 3] {
        let mut e = [1.0; 3];
        if let Some(f) = &self.cfg.failure
            && t >= f.from_s
        {
            e[f.axis] = f.effectiveness;
        }
        e
    }

    /// The flight: the named parts of one control period, repeated to the end of the active
    /// reference or until a part ends the flight.
    fn run(
        mut self,
        reference: &Solution<12, 3>,
        reference_eta: &CoeffFactors,
        shared: Option<&SharedGains>,
    ) -> FlightOutcome {
        let wall = Instant::now();
        let gains = match shared.filter(|s| s.fits(self.cfg, reference)) {
            Some(s) => Ok(Gains::FiniteHorizon(s.table.clone())),
            None => gains_for(self.cfg, reference, &CoeffFactors::NOMINAL),
        };
        let mut f = match gains {
            Ok(gains) => self.start(reference, reference_eta, gains),
            Err(e) => {
                let mut out = FlightOutcome::new(self.cfg);
                out.status = FlightStatus::GuidanceFailure(e.to_string());
                return out;
            }
        };
        let lim = CommandLimits::of(self.cfg);
        let status = loop {
            // The active reference's end as the period starts (a switch within the period
            // does not shorten its step).
            let tf = f.active.reference.tf_s;
            if f.t >= tf - TICK_S {
                break FlightStatus::Completed;
            }
            if let Err(s) = self.sense_and_estimate(&mut f) {
                break s;
            }
            let est = Estimates::of(self.cfg, &f.ukf);
            self.snapshot(&mut f);
            if f.k.is_multiple_of(self.guidance_every)
                && let Some(s) = self.guide(&mut f, &est, &lim)
            {
                break s;
            }
            let (h, m_c) = self.control_and_truth(&mut f, &est, &lim, tf, reference.t0_s);
            if let Some(s) = self.envelope_exit(&f.x) {
                break s;
            }
            self.record(&mut f, &lim, h, &m_c);
        };
        self.finish(f, status, wall)
    }

    /// The flight's state at the reference's start: the truth with the configured offsets and
    /// its surfaces trimmed to the reference's initial moment, the estimator from a first
    /// measurement, the command model at the measured attitude.
    fn start(
        &mut self,
        reference: &Solution<12, 3>,
        reference_eta: &CoeffFactors,
        gains: Gains,
    ) -> FlightState {
        let (cfg, v) = (self.cfg, self.v);
        let t = reference.t0_s;
        let x_ref0 = reference.state_at(t);
        let x0 = cfg.truth_initial(&x_ref0);
        let mut x = Truth::zeros();
        for i in 0..slot::SIX_DOF {
            x[i] = x0[i];
        }
        let q0 = dynamic_pressure_pa(&self.v, x0[idx::R], x0[idx::V]);
        let d0 = deflection_commands(&v, q0, &reference.control_at(t));
        for j in 0..3 {
            x[slot::deflection(j)] = d0[j];
        }
        let est_cfg = cfg.estimator;
        let z0 = navigation_measurement(
            x.as_slice(),
            est_cfg.position_sigma_m,
            est_cfg.speed_sigma_mps,
            &mut self.nav_rng,
        );
        let ukf = CoefficientEstimator::new(&v, &est_cfg, t, &z0, x[idx::GAMMA], x[idx::PSI]);
        let att_meas = self.measure_attitude(&x);
        FlightState {
            t,
            k: 0,
            x,
            ukf,
            filter_inputs: FlowInput::new(att_meas[0], att_meas[2]),
            att_meas,
            cmd_model: CommandModel::new(std::array::from_fn(|i| x[idx::ALPHA + i])),
            drive: DriveCache::default(),
            m_g: [0.0; 3],
            guard: PathGuard::new(cfg.guidance.path_guard),
            active: Active {
                gains,
                reference: reference.clone(),
                eta: *reference_eta,
                record: None,
            },
            policy: ReplanPolicy::default(),
            pending: None,
            replans: Vec::new(),
            hist: History::default(),
            attitude_error: Default::default(),
            snapshot_taken: false,
            out: FlightOutcome::new(cfg),
        }
    }

    /// Sensors, then the navigation filter (eqs. 15–18) over the period just ended, with the
    /// flow angles measured at both of its ends.
    fn sense_and_estimate(&mut self, f: &mut FlightState) -> Result<(), FlightStatus> {
        f.att_meas = self.measure_attitude(&f.x);
        let est_cfg = self.cfg.estimator;
        if f.k > 0 && f.k.is_multiple_of(self.filter_every) {
            let z = navigation_measurement(
                f.x.as_slice(),
                est_cfg.position_sigma_m,
                est_cfg.speed_sigma_mps,
                &mut self.nav_rng,
            );
            let now = FlowInput::new(f.att_meas[0], f.att_meas[2]);
            match f.ukf.step_between(f.filter_inputs, now, Some(&z)) {
                // A rejected update is counted by the estimator itself.
                Ok(_) => {}
                Err(e) => return Err(FlightStatus::EstimatorFailure(e.to_string())),
            }
        }
        if f.k.is_multiple_of(self.filter_every) {
            f.filter_inputs = FlowInput::new(f.att_meas[0], f.att_meas[2]);
        }
        Ok(())
    }

    /// The estimator's C_L and C_D errors once, at the configured snapshot time.
    fn snapshot(&self, f: &mut FlightState) {
        if !f.snapshot_taken && f.t >= self.cfg.estimate_snapshot_s - TICK_S {
            f.snapshot_taken = true;
            (f.out.cl_error_snapshot_pct, f.out.cd_error_snapshot_pct) =
                coefficient_errors_pct(&self.v, &f.ukf, &self.cfg.truth_eta, &f.x, f.att_meas[0]);
        }
    }

    /// Attitude control (eqs. 27–33) at the control rate, then one period of the truth with
    /// the deflection commands held; the command model advances alongside. Returns the
    /// step's length and the controller's moments.
    fn control_and_truth(
        &self,
        f: &mut FlightState,
        est: &Estimates,
        lim: &CommandLimits,
        tf: f64,
        t0: f64,
    ) -> (f64, [f64; 3]) {
        let v = self.v;
        if f.cmd_model.leash(&f.att_meas, lim.leash) {
            f.out.command_reseeds += 1;
        }
        // The bounds hold for the command issued: a command re-seeded from an attitude beyond
        // the path guard's bank bound goes back on it before the attitude loop sees it.
        let ceiling = f.guard.alpha_ceiling(&v, &est.eta_g, &est.nav);
        let (lo, hi) = lim.with_guard(f.guard.bounds(), ceiling);
        let q_hat = dynamic_pressure_pa(&self.v, est.nav[idx::R], est.nav[idx::V]);
        let brake = lim.brake_at(&v, q_hat);
        let drive = f.drive.along(&v, est);
        f.cmd_model.limit(&v, &drive, &lo, &hi, &brake);
        let cmd = f.cmd_model.command(&v, &drive);
        let m_c = self
            .smc
            .moments(&v, &drive, &f.att_meas, &cmd, v.moment_authority_n_m(q_hat));
        let delta_c = deflection_commands(&v, q_hat, &m_c);
        let h = self.dt.min(tf - f.t);
        let eff = self.effectiveness(f.t);
        f.x = self.step_truth(&f.x, &delta_c, eff, h);
        f.cmd_model.advance(&v, &drive, &cmd, h);
        if f.cmd_model.limit(&v, &drive, &lo, &hi, &brake) {
            f.out.command_limited_s += h;
        }
        let c = &f.cmd_model.state;
        if f.guard.bounds().binds(c[0], c[2]) {
            f.out.path_guard_s += h;
        }
        f.k += 1;
        // Time from the step count, not by summation: a tick due at 120 s lands on it.
        f.t = if h < self.dt {
            tf
        } else {
            t0 + f.k as f64 * self.dt
        };
        (h, m_c)
    }

    /// Why the truth ends the flight, if it does: a non-finite state, or outside the envelope
    /// (altitude and speed limits of the flight settings).
    fn envelope_exit(&self, x: &Truth) -> Option<FlightStatus> {
        if !x.iter().all(|c| c.is_finite()) {
            return Some(FlightStatus::NonFinite);
        }
        let env = &self.cfg.envelope;
        let alt = altitude_m(&self.v, x[idx::R]);
        if !(env.altitude_min_m..=env.altitude_max_m).contains(&alt)
            || x[idx::V] < env.speed_min_mps
        {
            return Some(FlightStatus::LeftEnvelope(format!(
                "altitude {alt:.0} m, speed {:.0} m/s",
                x[idx::V]
            )));
        }
        None
    }

    /// What the period adds to the outcome: path constraints and limits on the truth, the
    /// attitude tracking error against the guidance's command, the time history.
    fn record(&self, f: &mut FlightState, lim: &CommandLimits, h: f64, m_c: &[f64; 3]) {
        let cfg = self.cfg;
        let xs: [f64; 12] = std::array::from_fn(|i| f.x[i]);
        let (alpha, beta, sigma) = (xs[idx::ALPHA], xs[idx::BETA], xs[idx::SIGMA]);
        let pq = self
            .truth
            .path_quantities(xs[idx::R], xs[idx::V], alpha, &cfg.truth_eta);
        f.out.path.observe(
            &pq,
            &self.v.limits,
            alpha < lim.alpha_lo || alpha > lim.alpha_hi,
            beta.abs() > lim.beta_max,
            sigma.abs() > lim.bank_max,
            h,
        );
        f.out.path.observe_angles(alpha, beta, sigma);
        if let Some(i) = f.active.record {
            let excess = pq.excess_pct(&self.v.limits);
            let flown = &mut f.replans[i].flown_excess_pct;
            *flown = excess
                .into_iter()
                .fold(flown.max(f64::NEG_INFINITY), f64::max);
        }
        let c = &f.cmd_model.state;
        f.attitude_error[0].push(alpha - c[0]);
        f.attitude_error[1].push(beta - c[1]);
        f.attitude_error[2].push(wrap_pi(sigma - c[2]));
        if self.history_every > 0 && f.k.is_multiple_of(self.history_every) {
            f.hist.push(
                &self.truth,
                f.t,
                &xs,
                &f.active.reference.state_at(f.t),
                &f.cmd_model.state,
                &f.m_g,
                m_c,
                &slot::deflections(&f.x),
                &f.ukf,
                &cfg.truth_eta,
            );
        }
    }

    /// The outcome of a flight that ended with `status`.
    fn finish(&self, f: FlightState, status: FlightStatus, wall: Instant) -> FlightOutcome {
        let (cfg, v) = (self.cfg, self.v);
        let mut out = f.out;
        let xs: [f64; 12] = std::array::from_fn(|i| f.x[i]);
        out.status = status;
        out.final_time_s = f.t;
        out.final_state = xs;
        out.terminal = TerminalErrors::between(&xs, &f.active.reference.final_state());
        out.target_miss_m = if cfg.replan.enabled() {
            target_miss_m(&v, &xs, &cfg.replan)
        } else {
            f64::NAN
        };
        (out.cl_error_end_pct, out.cd_error_end_pct) =
            coefficient_errors_pct(&v, &f.ukf, &cfg.truth_eta, &f.x, f.att_meas[0]);
        out.eta_estimate = f.ukf.factors().to_array();
        out.filter_rejected = f.ukf.rejected();
        let e = &f.attitude_error;
        out.attitude_error_std_deg = std::array::from_fn(|i| e[i].std().to_degrees());
        out.attitude_error_max_deg = std::array::from_fn(|i| e[i].max_abs.to_degrees());
        (out.gain_knots, out.gain_knots_shifted) = f.active.gains.counts();
        out.replans = f.replans;
        out.reference_final_time_s = f.active.reference.tf_s;
        out.history = (self.history_every > 0).then_some(f.hist);
        out.wall_s = wall.elapsed().as_secs_f64();
        out
    }
}

/// The flight's state between control periods.
struct FlightState {
    /// Time, s.
    t: f64,
    /// Control periods flown.
    k: usize,
    /// The truth.
    x: Truth,
    /// The coefficient estimator (UKF).
    ukf: CoefficientEstimator,
    /// The flow angles at the start of the current filter period (its inputs).
    filter_inputs: FlowInput,
    /// The attitude measured at the start of this control period.
    att_meas: [f64; 6],
    /// The guidance's command model (expected flow angles and rates).
    cmd_model: CommandModel,
    /// Eq. 2's navigation terms for the command model and the attitude controller.
    drive: DriveCache,
    /// The guidance moment, held between guidance ticks, N·m.
    m_g: [f64; 3],
    /// The path guard, its bounds held between guidance ticks.
    guard: PathGuard,
    /// The reference being flown.
    active: Active,
    /// The replan triggers.
    policy: ReplanPolicy,
    /// A solved replan waiting for its switch.
    pending: Option<Pending>,
    /// Every replan asked.
    replans: Vec<ReplanRecord>,
    /// The time history.
    hist: History,
    /// α, β, σ tracking errors against the command model.
    attitude_error: [RunningStats; 3],
    /// Whether the estimator snapshot was taken.
    snapshot_taken: bool,
    /// The outcome filled as the flight goes.
    out: FlightOutcome,
}

/// What guidance and control use of the estimator in one period.
struct Estimates {
    /// The navigation state (point-mass part of the UKF's state).
    nav: [f64; 6],
    /// The estimated coefficient factors.
    eta_hat: CoeffFactors,
    /// The factors guidance and control use: the estimates, or nominal when they do not use
    /// them.
    eta_g: CoeffFactors,
}

impl Estimates {
    fn of(cfg: &FlightConfig, ukf: &CoefficientEstimator) -> Self {
        let eta_hat = ukf.factors();
        Self {
            nav: ukf.state(),
            eta_hat,
            eta_g: if cfg.guidance.use_estimates {
                eta_hat
            } else {
                CoeffFactors::NOMINAL
            },
        }
    }
}

/// Eq. 2's navigation terms ([`FlowDrive`]) with the estimates they were computed from: the
/// estimates change at the filter rate only, a fifth of the control periods.
#[derive(Default)]
struct DriveCache(Option<([f64; 6], CoeffFactors, FlowDrive)>);

impl DriveCache {
    /// The terms along the estimates `est`, computed again only when they changed.
    fn along(&mut self, v: &Vehicle, est: &Estimates) -> FlowDrive {
        match &self.0 {
            Some((nav, eta, d)) if *nav == est.nav && *eta == est.eta_g => *d,
            _ => {
                let d = FlowDrive::new(v, &est.eta_g, &est.nav);
                self.0 = Some((est.nav, est.eta_g, d));
                d
            }
        }
    }
}

/// The estimator's C_L and C_D errors, % of the truth's, at the measured α and the true speed.
fn coefficient_errors_pct(
    v: &Vehicle,
    ukf: &CoefficientEstimator,
    truth_eta: &CoeffFactors,
    x: &Truth,
    alpha_meas: f64,
) -> (f64, f64) {
    let (cl, cd) = ukf.coefficients(alpha_meas);
    let cl_t = v.aero.cl(x[idx::ALPHA], x[idx::V], truth_eta);
    let cd_t = v.aero.cd(x[idx::ALPHA], x[idx::V], truth_eta);
    (error_pct(cl, cl_t), error_pct(cd, cd_t))
}

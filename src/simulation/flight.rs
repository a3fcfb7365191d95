//! One closed-loop flight (the paper's Figure 1): truth 6-DOF model with its own coefficients
//! and second-order actuators, noisy navigation and attitude sensors, the UKF, LQR guidance
//! with its command model, the sliding-mode attitude controller, and online replanning.
//!
//! Timing: the truth and the SMC advance with the control period; guidance and the UKF run on
//! whole multiples of it. Sensor values are sampled at the start of each control period and
//! every command is held over it (zero-order hold), as on a flight computer. A replan is solved
//! synchronously, but the flight computer is taken to have spent its wall time on it: the new
//! reference becomes usable `wall_s` after the state it started from.

use super::config::FlightConfig;
use super::config::GainMode;
use super::outcome::{
    FlightOutcome, FlightStatus, History, ReplanPath, ReplanRecord, ReplanStatus, RunningStats,
    TerminalErrors,
};
use crate::control::{SlidingModeController, deflection_commands};
use crate::dynamics::{SecondOrderActuator, SixDofTerms, rk4_step};
use crate::estimation::CoefficientEstimator;
use crate::estimation::coefficients::navigation_measurement;
use crate::estimation::coefficients::{FlowInput, StepOutcome};
use crate::guidance::lqr::GainTable;
use crate::guidance::{CommandModel, GainSchedule, RiccatiError, state_error, wrap_pi};
use crate::trajectory::Solution;
use crate::trajectory::Status;
use crate::trajectory::reentry::ReentryCost;
use crate::trajectory::replan::{ReplanGuess, ReplanProblem, Replanned};
use crate::vehicle::{CoeffFactors, Vehicle};
use nalgebra::SVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::time::Instant;

/// The reference being flown, the factors it was planned with and its gains.
struct Active {
    reference: Solution<12, 3>,
    eta: CoeffFactors,
    gains: Gains,
}

/// The gains of the active reference.
enum Gains {
    Frozen(GainSchedule),
    FiniteHorizon(GainTable),
}

impl Gains {
    fn gain(
        &mut self,
        t: f64,
        v: &Vehicle,
        eta: &CoeffFactors,
        reference: &Solution<12, 3>,
    ) -> Result<nalgebra::SMatrix<f64, 3, 12>, RiccatiError> {
        match self {
            Gains::Frozen(s) => s.gain(t, v, eta, reference),
            Gains::FiniteHorizon(g) => Ok(g.gain(t)),
        }
    }

    fn counts(&self) -> (usize, usize) {
        match self {
            Gains::Frozen(s) => (s.solved, s.shifted),
            Gains::FiniteHorizon(_) => (0, 0),
        }
    }
}

/// The finite-horizon gain table of an offline reference (eq. 26 integrated backward with the
/// nominal factors), computed once and shared by every run of a campaign that flies that
/// reference with the same vehicle model and guidance settings: it depends on nothing else,
/// and it is about a tenth of a flight's cost. Frozen-gain guidance has nothing to share (its
/// schedule fills lazily with each run's estimates).
#[derive(Debug, Clone)]
pub struct SharedGains {
    table: GainTable,
    vehicle: Vehicle,
    guidance: super::config::GuidanceSettings,
    reference: [u64; 4],
}

/// The guidance gains of `reference` for flights of `cfg`, linearized with the factors `eta`.
fn gains_for(
    cfg: &FlightConfig,
    reference: &Solution<12, 3>,
    eta: &CoeffFactors,
) -> Result<Gains, RiccatiError> {
    let g = cfg.guidance;
    Ok(match g.gain_mode {
        GainMode::Frozen => {
            Gains::Frozen(GainSchedule::new(reference, &g.weights, g.knot_spacing_s))
        }
        GainMode::FiniteHorizon => Gains::FiniteHorizon(GainTable::finite_horizon(
            &cfg.vehicle,
            eta,
            reference,
            &g.weights,
            &g.terminal_weights,
            g.knot_spacing_s,
        )?),
    })
}

/// A cheap identity of a reference: final time, node count and final state bits (a guard
/// against sharing a table across references, not a proof).
fn fingerprint(r: &Solution<12, 3>) -> [u64; 4] {
    let xf = r.final_state();
    [
        r.tf_s.to_bits(),
        r.node_times_s.len() as u64,
        xf[0].to_bits(),
        xf[2].to_bits(),
    ]
}

impl SharedGains {
    /// The table for flights of `config` along `reference`; None for frozen-gain guidance.
    pub fn new(
        config: &FlightConfig,
        reference: &Solution<12, 3>,
    ) -> Result<Option<Self>, RiccatiError> {
        Ok(
            match gains_for(config, reference, &CoeffFactors::NOMINAL)? {
                Gains::FiniteHorizon(table) => Some(Self {
                    table,
                    vehicle: config.vehicle,
                    guidance: config.guidance,
                    reference: fingerprint(reference),
                }),
                Gains::Frozen(_) => None,
            },
        )
    }

    /// Whether this table is the one a flight of `config` along `reference` would compute.
    fn fits(&self, config: &FlightConfig, reference: &Solution<12, 3>) -> bool {
        self.vehicle == config.vehicle
            && self.guidance == config.guidance
            && self.reference == fingerprint(reference)
    }
}

/// Samples of the active reference that seed a replan: the guess is interpolated linearly
/// onto at most ~100 collocation points, so 120 samples (15 s apart on a 1800 s remainder)
/// lose nothing.
const GUESS_SAMPLES: usize = 120;

/// A solved replan waiting for its switch time.
struct Pending {
    reference: Solution<12, 3>,
    eta: CoeffFactors,
    available_s: f64,
    switch_s: f64,
    record: usize,
}

/// Truth state: the 12 states of eq. 9 then (δ, δ̇) of the three actuators.
type Truth = SVector<f64, 18>;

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
) -> Result<FlightOutcome, crate::config::Invalid> {
    fly_shared(config, reference, reference_eta, None)
}

/// [`fly`] with the offline reference's gain table computed beforehand (a campaign computes it
/// once for all its runs); a table that does not fit the flight is not used.
pub fn fly_shared(
    config: &FlightConfig,
    reference: &Solution<12, 3>,
    reference_eta: &CoeffFactors,
    shared: Option<&SharedGains>,
) -> Result<FlightOutcome, crate::config::Invalid> {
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
        let s = &self.cfg.attitude_sensor;
        let (sa, sw) = (
            s.angle_sigma_deg.to_radians(),
            s.rate_sigma_deg_s.to_radians(),
        );
        std::array::from_fn(|i| {
            let n: f64 = StandardNormal.sample(&mut self.att_rng);
            x[6 + i] + n * if i < 3 { sa } else { sw }
        })
    }

    fn dynamic_pressure(&self, r_m: f64, v_mps: f64) -> f64 {
        0.5 * self.v.atmosphere.density(r_m - self.v.earth.radius_m) * v_mps * v_mps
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
            let m = v.control_moments(terms.dynamic_pressure_pa(), [s[12], s[14], s[16]], eff);
            let d = terms.rhs(v, &xs, &m, eta);
            let mut out = Truth::zeros();
            for i in 0..12 {
                out[i] = d[i];
            }
            for j in 0..3 {
                let a = act.derivative([s[12 + 2 * j], s[13 + 2 * j]], cmd[j]);
                out[12 + 2 * j] = a[0];
                out[13 + 2 * j] = a[1];
            }
            out
        };
        let mut next = rk4_step(&mut f, 0.0, x, h);
        for j in 0..3 {
            let c = act.clamp_state([next[12 + 2 * j], next[13 + 2 * j]]);
            next[12 + 2 * j] = c[0];
            next[13 + 2 * j] = c[1];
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

    #[allow(clippy::too_many_arguments)]
    fn replan(
        &self,
        t: f64,
        x0: &[f64; 12],
        eta: &CoeffFactors,
        active: &Active,
        switch_s: f64,
        records: &mut Vec<ReplanRecord>,
    ) -> Option<Pending> {
        let rs = &self.cfg.replan;
        let p = &rs.planner;
        // The replan starts at `t` in every case (its record, its wall time from `t`); with
        // `plan_from_switch` the problem starts at the switch, from the predicted state.
        let (t_plan, x_plan) = if rs.plan_from_switch && switch_s > t {
            let (now, then) = (
                active.reference.state_at(t),
                active.reference.state_at(switch_s),
            );
            (
                switch_s,
                std::array::from_fn(|i| x0[i] + (then[i] - now[i])),
            )
        } else {
            (t, *x0)
        };
        let mut planning = self.v;
        let m = rs.limit_margin_deg;
        planning.limits.alpha_min_deg += m;
        planning.limits.alpha_max_deg -= m;
        planning.limits.bank_max_deg -= m;
        let problem = ReplanProblem {
            vehicle: planning,
            eta: *eta,
            t0_s: t_plan,
            x0: x_plan,
            cost: target_cost(rs),
            terminal: rs.terminal,
            // A late replan has less than the planner's minimum final time left.
            final_time_s: [
                t_plan
                    + p.final_time_min_s
                        .min(0.5 * (active.reference.tf_s - t_plan)),
                t_plan + p.final_time_max_s,
            ],
            guess: ReplanGuess::from_reference(&active.reference, t_plan, GUESS_SAMPLES),
        };
        let mut rec = ReplanRecord {
            start_s: t,
            wall_s: 0.0,
            iterations: 0,
            // Until the solve says otherwise: a record is only pushed once it has.
            status: ReplanStatus::Error,
            accepted: false,
            switch_s: f64::NAN,
            delay_s: f64::NAN,
            planned_miss_m: f64::NAN,
            final_time_s: f64::NAN,
            recovery: None,
            problem: None,
            path: ReplanPath::Kept,
            note: String::new(),
        };
        let out = if let Some(outside) = problem.outside_domain() {
            rec.status = ReplanStatus::Skipped;
            rec.path = ReplanPath::Skipped;
            rec.note = outside.to_string();
            None
        } else {
            let start = Instant::now();
            let result = problem.solve(p);
            let wall_s = start.elapsed().as_secs_f64();
            rec.wall_s = wall_s;
            match result {
                Ok(Replanned { plan, recovery }) => {
                    rec.iterations = plan.iterations();
                    rec.status = plan.reference.status.into();
                    rec.final_time_s = plan.reference.tf_s;
                    rec.planned_miss_m = target_miss_m(&self.v, &plan.reference.final_state(), rs);
                    rec.recovery = Some(recovery);
                    if plan.reference.status == Status::Converged {
                        rec.accepted = true;
                        rec.path = ReplanPath::Switched;
                        Some(Pending {
                            reference: plan.reference,
                            eta: *eta,
                            available_s: t + wall_s,
                            switch_s,
                            record: records.len(),
                        })
                    } else {
                        rec.note = plan.reference.message.clone();
                        None
                    }
                }
                Err(e) => {
                    rec.status = ReplanStatus::Error;
                    rec.note = e.to_string();
                    None
                }
            }
        };
        if self.cfg.record_replan_problems {
            rec.problem = Some(Box::new(problem));
        }
        records.push(rec);
        out
    }

    fn run(
        mut self,
        reference: &Solution<12, 3>,
        reference_eta: &CoeffFactors,
        shared: Option<&SharedGains>,
    ) -> FlightOutcome {
        let wall = Instant::now();
        let cfg = self.cfg;
        let v = self.v;
        let lim = v.limits;
        let (alpha_lo, alpha_hi) = (
            lim.alpha_min_deg.to_radians(),
            lim.alpha_max_deg.to_radians(),
        );
        let beta_max = lim.beta_max_deg.to_radians();
        let bank_max = lim.bank_max_deg.to_radians();
        let moment_cap = v
            .planning_moment_max_n_m()
            .map(|m| m * cfg.guidance.moment_margin);
        let leash = cfg.guidance.leash_deg.to_radians();
        let cm = cfg.guidance.limit_margin_deg.to_radians();
        let cmd_lo = [alpha_lo + cm, -beta_max + cm, -bank_max + cm];
        let cmd_hi = [alpha_hi - cm, beta_max - cm, bank_max - cm];
        let new_gains = |r: &Solution<12, 3>, eta: &CoeffFactors| gains_for(cfg, r, eta);
        let mut out = FlightOutcome::new(cfg);
        let gains0 = match shared.filter(|s| s.fits(cfg, reference)) {
            Some(s) => Ok(Gains::FiniteHorizon(s.table.clone())),
            None => new_gains(reference, &CoeffFactors::NOMINAL),
        };
        let gains0 = match gains0 {
            Ok(g) => g,
            Err(e) => {
                out.status = FlightStatus::GuidanceFailure(e.to_string());
                return out;
            }
        };
        let mut active = Active {
            gains: gains0,
            reference: reference.clone(),
            eta: *reference_eta,
        };
        let mut pending: Option<Pending> = None;
        let mut replans: Vec<ReplanRecord> = Vec::new();
        let mut scheduled_done = false;
        let mut next_check_s = f64::NEG_INFINITY;
        let mut event_replans = 0usize;
        let mut last_replan_s = f64::NEG_INFINITY;

        // Truth at the reference's start, with the configured offsets; surfaces trimmed to
        // the reference's initial moment.
        let mut t = reference.t0_s;
        let x_ref0 = reference.state_at(t);
        let x0 = cfg.truth_initial(&x_ref0);
        let mut x = Truth::zeros();
        for i in 0..12 {
            x[i] = x0[i];
        }
        let q0 = self.dynamic_pressure(x0[0], x0[3]);
        let d0 = deflection_commands(&v, q0, &reference.control_at(t));
        for j in 0..3 {
            x[12 + 2 * j] = d0[j];
        }

        let est_cfg = cfg.estimator;
        let z0 = navigation_measurement(
            x.as_slice(),
            est_cfg.position_sigma_m,
            est_cfg.speed_sigma_mps,
            &mut self.nav_rng,
        );
        let mut ukf = CoefficientEstimator::new(&v, &est_cfg, t, &z0, x[4], x[5]);
        let mut att_meas = self.measure_attitude(&x);
        let mut filter_inputs = FlowInput::new(att_meas[0], att_meas[2]);
        let mut cmd_model = CommandModel::new(std::array::from_fn(|i| x[6 + i]));

        let mut hist = History::default();
        let mut err_alpha = RunningStats::default();
        let mut err_beta = RunningStats::default();
        let mut err_sigma = RunningStats::default();
        let mut filter_rejected = 0usize;
        let mut m_g = [0.0; 3];
        let mut record_100 = false;

        let mut k: usize = 0;
        let status = loop {
            let tf = active.reference.tf_s;
            if t >= tf - 1e-9 {
                break FlightStatus::Completed;
            }
            att_meas = self.measure_attitude(&x);
            // Navigation filter (eqs. 15–18) over the period just ended, with the flow angles
            // measured at both of its ends.
            if k > 0 && k.is_multiple_of(self.filter_every) {
                let z = navigation_measurement(
                    x.as_slice(),
                    est_cfg.position_sigma_m,
                    est_cfg.speed_sigma_mps,
                    &mut self.nav_rng,
                );
                let now = FlowInput::new(att_meas[0], att_meas[2]);
                match ukf.step_between(filter_inputs, now, Some(&z)) {
                    Ok(StepOutcome::Rejected(_)) => filter_rejected += 1,
                    Ok(_) => {}
                    Err(e) => break FlightStatus::EstimatorFailure(e.to_string()),
                }
            }
            if k.is_multiple_of(self.filter_every) {
                filter_inputs = FlowInput::new(att_meas[0], att_meas[2]);
            }
            let nav = ukf.state();
            let eta_hat = ukf.factors();
            let eta_g = if cfg.guidance.use_estimates {
                eta_hat
            } else {
                CoeffFactors::NOMINAL
            };
            if !record_100 && t >= 100.0 - 1e-9 {
                record_100 = true;
                (out.cl_error_100s_pct, out.cd_error_100s_pct) =
                    coefficient_errors_pct(&v, &ukf, &cfg.truth_eta, &x, att_meas[0]);
            }

            if k.is_multiple_of(self.guidance_every) {
                // Replanning (paper section 4.4, or event-driven).
                let x_hat: [f64; 12] =
                    std::array::from_fn(|i| if i < 6 { nav[i] } else { att_meas[i - 6] });
                if let Some(p) = cfg.replan.scheduled
                    && !scheduled_done
                    && t >= p.start_s - 1e-9
                {
                    scheduled_done = true;
                    last_replan_s = t;
                    pending = self.replan(t, &x_hat, &eta_hat, &active, p.switch_s, &mut replans);
                }
                if let Some(p) = cfg.replan.event
                    && pending.is_none()
                    && t >= p.earliest_s - 1e-9
                    && t >= next_check_s - 1e-9
                {
                    next_check_s = t + p.check_interval_s;
                    let drift = coefficient_drift(
                        &v,
                        &active.reference,
                        t,
                        &active.eta,
                        &eta_hat,
                        &ukf.factor_std(),
                        p.significance,
                    );
                    if event_replans < p.max_replans
                        && t - last_replan_s >= p.min_interval_s - 1e-9
                        && active.reference.tf_s - t >= p.min_remaining_s
                        && drift > p.threshold
                    {
                        event_replans += 1;
                        last_replan_s = t;
                        pending =
                            self.replan(t, &x_hat, &eta_hat, &active, t + p.window_s, &mut replans);
                    }
                }
                if let Some(p) = pending.take() {
                    if t >= p.switch_s - 1e-9 && t >= p.available_s - 1e-9 {
                        let rec = &mut replans[p.record];
                        match new_gains(&p.reference, &eta_g) {
                            Ok(gains) => {
                                rec.switch_s = t;
                                rec.delay_s = (t - p.switch_s).max(0.0);
                                active = Active {
                                    gains,
                                    reference: p.reference,
                                    eta: p.eta,
                                };
                            }
                            Err(e) => {
                                rec.accepted = false;
                                rec.path = ReplanPath::Kept;
                                rec.note = format!("no gains: {e}");
                            }
                        }
                        if t >= active.reference.tf_s - 1e-9 {
                            break FlightStatus::Completed;
                        }
                    } else {
                        pending = Some(p);
                    }
                }
                // LQR guidance (eqs. 19–26): M_g = M_ref + ΔU, ΔU = −K ΔX.
                let x_ref = active.reference.state_at(t);
                let u_ref = active.reference.control_at(t);
                let gain = match active.gains.gain(t, &v, &eta_g, &active.reference) {
                    Ok(g) => g,
                    Err(e) => break FlightStatus::GuidanceFailure(e.to_string()),
                };
                let dx = SVector::<f64, 12>::from(state_error(&x_hat, &x_ref));
                let du = -(gain * dx);
                m_g = std::array::from_fn(|i| {
                    (u_ref[i] + du[i]).clamp(-moment_cap[i], moment_cap[i])
                });
                cmd_model.moment_n_m = m_g;
            }

            // Attitude control (eqs. 27–33) at the control rate.
            if cmd_model.leash(&att_meas, leash) {
                out.command_reseeds += 1;
            }
            let cmd = cmd_model.command(&v, &eta_g, &nav);
            let q_hat = self.dynamic_pressure(nav[0], nav[3]);
            let m_c = self.smc.moments(
                &v,
                &eta_g,
                &nav,
                &att_meas,
                &cmd,
                v.moment_authority_n_m(q_hat),
            );
            let delta_c = deflection_commands(&v, q_hat, &m_c);

            // Truth.
            let h = self.dt.min(tf - t);
            let eff = self.effectiveness(t);
            x = self.step_truth(&x, &delta_c, eff, h);
            cmd_model.advance(&v, &eta_g, &nav, &cmd, h);
            if cmd_model.limit(&v, &eta_g, &nav, &cmd_lo, &cmd_hi) {
                out.command_limited_s += h;
            }
            k += 1;
            // Time from the step count, not by summation: a tick due at 120 s lands on it.
            t = if h < self.dt {
                tf
            } else {
                reference.t0_s + k as f64 * self.dt
            };

            if !x.iter().all(|c| c.is_finite()) {
                break FlightStatus::NonFinite;
            }
            let alt = x[0] - v.earth.radius_m;
            if !(ENVELOPE_ALTITUDE_M.0..=ENVELOPE_ALTITUDE_M.1).contains(&alt)
                || x[3] < ENVELOPE_SPEED_MIN_MPS
            {
                break FlightStatus::LeftEnvelope(format!(
                    "altitude {alt:.0} m, speed {:.0} m/s",
                    x[3]
                ));
            }

            // Path constraints and limits, on the truth.
            let xs: [f64; 12] = std::array::from_fn(|i| x[i]);
            let pq = self
                .truth
                .path_quantities(xs[0], xs[3], xs[6], &cfg.truth_eta);
            out.path.observe(
                &pq,
                &lim,
                xs[6] < alpha_lo || xs[6] > alpha_hi,
                xs[7].abs() > beta_max,
                xs[8].abs() > bank_max,
                h,
            );
            out.path.observe_angles(xs[6], xs[7], xs[8]);
            // Attitude tracking error against the guidance's command.
            err_alpha.push(xs[6] - cmd_model.state[0]);
            err_beta.push(xs[7] - cmd_model.state[1]);
            err_sigma.push(wrap_pi(xs[8] - cmd_model.state[2]));

            if self.history_every > 0 && k.is_multiple_of(self.history_every) {
                hist.push(
                    &self.truth,
                    t,
                    &xs,
                    &active.reference.state_at(t),
                    &cmd_model.state,
                    &m_g,
                    &m_c,
                    &[x[12], x[14], x[16]],
                    &ukf,
                    &cfg.truth_eta,
                );
            }
        };

        let xs: [f64; 12] = std::array::from_fn(|i| x[i]);
        out.status = status;
        out.end_time_s = t;
        out.final_state = xs;
        out.terminal = TerminalErrors::between(&xs, &active.reference.final_state());
        out.target_miss_m = if cfg.replan.enabled() {
            target_miss_m(&v, &xs, &cfg.replan)
        } else {
            f64::NAN
        };
        (out.cl_error_end_pct, out.cd_error_end_pct) =
            coefficient_errors_pct(&v, &ukf, &cfg.truth_eta, &x, att_meas[0]);
        out.eta_estimate = ukf.factors().to_array();
        out.filter_rejected = filter_rejected;
        out.attitude_error_std_deg = [
            err_alpha.std().to_degrees(),
            err_beta.std().to_degrees(),
            err_sigma.std().to_degrees(),
        ];
        out.attitude_error_max_deg = [
            err_alpha.max_abs.to_degrees(),
            err_beta.max_abs.to_degrees(),
            err_sigma.max_abs.to_degrees(),
        ];
        (out.gain_knots, out.gain_knots_shifted) = active.gains.counts();
        out.replans = replans;
        out.reference_final_time_s = active.reference.tf_s;
        out.history = (self.history_every > 0).then_some(hist);
        out.wall_s = wall.elapsed().as_secs_f64();
        out
    }
}

/// Altitudes outside which a run is over (the vehicle has left any meaningful envelope), m.
const ENVELOPE_ALTITUDE_M: (f64, f64) = (5_000.0, 150_000.0);
/// Speed below which a run is over, m/s.
const ENVELOPE_SPEED_MIN_MPS: f64 = 100.0;

/// Samples of the remaining reference the drift is evaluated on.
const DRIFT_SAMPLES: usize = 24;

/// Largest relative change of C_L or C_D along the rest of `reference` (from `t`) between the
/// factors it was planned with and the estimates, counting only factors that moved by more
/// than `significance` standard deviations.
fn coefficient_drift(
    v: &Vehicle,
    reference: &Solution<12, 3>,
    t: f64,
    planned: &CoeffFactors,
    estimate: &CoeffFactors,
    estimate_std: &[f64; 6],
    significance: f64,
) -> f64 {
    let p = planned.to_array();
    let e = estimate.to_array();
    let moved = CoeffFactors::from_array(std::array::from_fn(|i| {
        if (e[i] - p[i]).abs() > significance * estimate_std[i] {
            e[i]
        } else {
            p[i]
        }
    }));
    (0..=DRIFT_SAMPLES)
        .map(|k| {
            let tk = t + (reference.tf_s - t) * k as f64 / DRIFT_SAMPLES as f64;
            let x = reference.state_at(tk);
            let (alpha, speed) = (x[6], x[3]);
            let (cla, cda) = (
                v.aero.cl(alpha, speed, planned),
                v.aero.cd(alpha, speed, planned),
            );
            let (clb, cdb) = (
                v.aero.cl(alpha, speed, &moved),
                v.aero.cd(alpha, speed, &moved),
            );
            ((clb - cla) / cla).abs().max(((cdb - cda) / cda).abs())
        })
        .fold(0.0, f64::max)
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
    let cl_t = v.aero.cl(x[6], x[3], truth_eta);
    let cd_t = v.aero.cd(x[6], x[3], truth_eta);
    (100.0 * (cl - cl_t) / cl_t, 100.0 * (cd - cd_t) / cd_t)
}

/// Distance from `x` to the replan target, m (altitude difference and great-circle distance at
/// the target's radius, combined).
fn target_miss_m(v: &Vehicle, x: &[f64; 12], rs: &super::config::ReplanSettings) -> f64 {
    target_cost(rs).target_miss_m(v, x)
}

/// J_GPM2 to the replan target.
fn target_cost(rs: &super::config::ReplanSettings) -> ReentryCost {
    ReentryCost::TargetMiss {
        altitude_m: rs.target.altitude_m,
        longitude_deg: rs.target.longitude_deg,
        latitude_deg: rs.target.latitude_deg,
    }
}

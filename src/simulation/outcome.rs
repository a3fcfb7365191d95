//! What a closed-loop flight produces: status, terminal errors, path-constraint and attitude
//! statistics, estimator errors, replan records and, when asked, the time history.

use super::config::FlightConfig;
use crate::dynamics::idx;
use crate::estimation::CoefficientEstimator;
use crate::vehicle::{CoeffFactors, Limits, PathQuantities, Vehicle};
use reentry_schema::flight::history as h;

/// How a flight ended.
#[derive(Debug, Clone, PartialEq)]
pub enum FlightStatus {
    /// Reached the active reference's final time.
    Completed,
    /// Left the flight envelope (altitude or speed), with the state that did.
    LeftEnvelope(String),
    /// The state stopped being finite.
    NonFinite,
    /// The guidance could not compute a gain.
    GuidanceFailure(String),
    /// The estimator failed beyond repair.
    EstimatorFailure(String),
}

impl FlightStatus {
    /// Short name for tables.
    pub fn as_str(&self) -> &'static str {
        match self {
            FlightStatus::Completed => "completed",
            FlightStatus::LeftEnvelope(_) => "left_envelope",
            FlightStatus::NonFinite => "non_finite",
            FlightStatus::GuidanceFailure(_) => "guidance_failure",
            FlightStatus::EstimatorFailure(_) => "estimator_failure",
        }
    }

    /// The reason, empty when completed.
    pub fn reason(&self) -> String {
        match self {
            FlightStatus::Completed => String::new(),
            FlightStatus::NonFinite => "a state became non-finite".into(),
            FlightStatus::LeftEnvelope(s)
            | FlightStatus::GuidanceFailure(s)
            | FlightStatus::EstimatorFailure(s) => s.clone(),
        }
    }
}

pub use crate::dynamics::state::{bearing, central_angle};

/// Terminal errors of the truth against the reference's final point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TerminalErrors {
    /// Altitude error, m (truth − reference).
    pub altitude_m: f64,
    /// Horizontal position error, great-circle distance at the reference's final radius, m.
    pub position_m: f64,
    /// East component of the horizontal error at the reference's final point, m: the
    /// great-circle distance times the sine of its bearing, so east² + north² = position².
    pub east_m: f64,
    /// North component of the horizontal error, m (distance times the cosine of the bearing).
    pub north_m: f64,
    /// Speed error, m/s.
    pub speed_mps: f64,
    /// Flight-path-angle error, deg.
    pub flight_path_deg: f64,
    /// Heading error, deg.
    pub heading_deg: f64,
}

impl TerminalErrors {
    /// No errors: those of a state that is not a state (non-finite), every one NaN.
    pub const UNDEFINED: Self = Self {
        altitude_m: f64::NAN,
        position_m: f64::NAN,
        east_m: f64::NAN,
        north_m: f64::NAN,
        speed_mps: f64::NAN,
        flight_path_deg: f64::NAN,
        heading_deg: f64::NAN,
    };

    /// Errors of `x` against `x_ref`; all NaN when `x` is not finite (a state that overflowed
    /// has no distance to the reference, and one finite error among NaN ones would reach the
    /// campaign's percentiles as if it were one).
    pub fn between(x: &[f64; 12], x_ref: &[f64; 12]) -> Self {
        if x.iter().any(|v| !v.is_finite()) {
            return Self::UNDEFINED;
        }
        let position_m = x_ref[idx::R]
            * central_angle(
                x[idx::THETA],
                x[idx::PHI],
                x_ref[idx::THETA],
                x_ref[idx::PHI],
            );
        let azimuth = bearing(
            x_ref[idx::THETA],
            x_ref[idx::PHI],
            x[idx::THETA],
            x[idx::PHI],
        );
        Self {
            altitude_m: x[idx::R] - x_ref[idx::R],
            position_m,
            east_m: position_m * azimuth.sin(),
            north_m: position_m * azimuth.cos(),
            speed_mps: x[idx::V] - x_ref[idx::V],
            flight_path_deg: (x[idx::GAMMA] - x_ref[idx::GAMMA]).to_degrees(),
            heading_deg: crate::guidance::wrap_pi(x[idx::PSI] - x_ref[idx::PSI]).to_degrees(),
        }
    }
}

/// Running mean, standard deviation and largest magnitude (Welford).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunningStats {
    n: u64,
    mean: f64,
    m2: f64,
    /// Largest |value| seen.
    pub max_abs: f64,
}

impl RunningStats {
    /// Add a value.
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
        self.max_abs = self.max_abs.max(x.abs());
    }

    /// Population standard deviation (0 for fewer than two values).
    pub fn std(&self) -> f64 {
        if self.n < 2 {
            0.0
        } else {
            (self.m2 / self.n as f64).sqrt()
        }
    }
}

/// Extremes of the path quantities and time spent beyond each limit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathStats {
    /// Largest heating rate, W/m².
    pub max_heat_rate_w_m2: f64,
    /// Largest dynamic pressure, Pa.
    pub max_dynamic_pressure_pa: f64,
    /// Largest load factor, g0.
    pub max_load_factor: f64,
    /// Time above the heating limit, s.
    pub heat_rate_violation_s: f64,
    /// Time above the dynamic-pressure limit, s.
    pub dynamic_pressure_violation_s: f64,
    /// Time above the load-factor limit, s.
    pub load_factor_violation_s: f64,
    /// Time with α outside its limits, s.
    pub alpha_violation_s: f64,
    /// Time with |β| above its limit, s.
    pub beta_violation_s: f64,
    /// Time with |σ| above its limit, s.
    pub bank_violation_s: f64,
    /// Smallest α, rad.
    pub alpha_min_rad: f64,
    /// Largest α, rad.
    pub alpha_max_rad: f64,
    /// Largest |β|, rad.
    pub beta_max_abs_rad: f64,
    /// Largest |σ|, rad.
    pub bank_max_abs_rad: f64,
}

impl PathStats {
    fn new() -> Self {
        Self {
            alpha_min_rad: f64::INFINITY,
            alpha_max_rad: f64::NEG_INFINITY,
            ..Self::default()
        }
    }

    /// Account one step of length `h_s`.
    #[allow(clippy::too_many_arguments)]
    pub fn observe(
        &mut self,
        pq: &PathQuantities<f64>,
        lim: &Limits,
        alpha_out: bool,
        beta_out: bool,
        bank_out: bool,
        h_s: f64,
    ) {
        self.max_heat_rate_w_m2 = self.max_heat_rate_w_m2.max(pq.heat_rate_w_m2);
        self.max_dynamic_pressure_pa = self.max_dynamic_pressure_pa.max(pq.dynamic_pressure_pa);
        self.max_load_factor = self.max_load_factor.max(pq.load_factor);
        let over = |c: bool| if c { h_s } else { 0.0 };
        self.heat_rate_violation_s += over(pq.heat_rate_w_m2 > lim.heat_rate_max_w_m2);
        self.dynamic_pressure_violation_s +=
            over(pq.dynamic_pressure_pa > lim.dynamic_pressure_max_pa);
        self.load_factor_violation_s += over(pq.load_factor > lim.load_factor_max);
        self.alpha_violation_s += over(alpha_out);
        self.beta_violation_s += over(beta_out);
        self.bank_violation_s += over(bank_out);
    }

    /// The largest excess over each path limit (heating, dynamic pressure, load factor), % of
    /// the limit; negative: the margin left at the closest approach.
    pub fn excess_pct(&self, lim: &Limits) -> [f64; 3] {
        PathQuantities {
            heat_rate_w_m2: self.max_heat_rate_w_m2,
            dynamic_pressure_pa: self.max_dynamic_pressure_pa,
            load_factor: self.max_load_factor,
        }
        .excess_pct(lim)
    }

    /// Track the flow-angle extremes.
    pub fn observe_angles(&mut self, alpha: f64, beta: f64, sigma: f64) {
        self.alpha_min_rad = self.alpha_min_rad.min(alpha);
        self.alpha_max_rad = self.alpha_max_rad.max(alpha);
        self.beta_max_abs_rad = self.beta_max_abs_rad.max(beta.abs());
        self.bank_max_abs_rad = self.bank_max_abs_rad.max(sigma.abs());
    }
}

/// One online trajectory regeneration.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplanRecord {
    /// Time of the state the solve started from, s.
    pub start_s: f64,
    /// Wall time of the solve, s.
    pub wall_s: f64,
    /// SCP iterations (both stages).
    pub iterations: usize,
    /// How the solve ended (`Error`: it could not be posed or solved; the note says why).
    pub status: ReplanStatus,
    /// Whether the new reference was accepted (converged).
    pub accepted: bool,
    /// Time the guidance switched to it, s (NaN if it never did).
    pub switch_s: f64,
    /// Switch delay beyond the scheduled switch time, s.
    pub delay_s: f64,
    /// Distance of the planned final point from the target, m.
    pub planned_miss_m: f64,
    /// Final time of the new reference, s.
    pub final_time_s: f64,
    /// How the new reference recovers path limits the start was beyond (None: no solution).
    pub recovery: Option<crate::trajectory::replan::Recovery>,
    /// Largest excess of the truth over the vehicle's path limits while the flight flew this
    /// replan's reference, % of the limit (negative: the margin left; NaN: never flown).
    pub flown_excess_pct: f64,
    /// The problem solved, when the flight records them
    /// ([`FlightConfig::record_replan_problems`](super::FlightConfig)).
    pub problem: Option<Box<crate::trajectory::replan::ReplanProblem>>,
    /// How far below the target's altitude the plan to fly aims, m: 0 for the target itself,
    /// a fallback's drop, or the drop of the fallback the flight was flying (a later replan
    /// aims where it goes; NaN: no plan to fly).
    pub aim_drop_m: f64,
    /// What the flight did with the replan.
    pub path: ReplanPath,
    /// Why it was skipped or not accepted (the planner's message), empty otherwise.
    pub note: String,
}

impl ReplanRecord {
    /// The record of a replan asked at `start_s`, before its solve: `Error` and the active
    /// reference kept until the solve says otherwise (a record is only pushed once it has).
    pub(crate) fn asked(start_s: f64) -> Self {
        Self {
            start_s,
            wall_s: 0.0,
            iterations: 0,
            status: ReplanStatus::Error,
            accepted: false,
            switch_s: f64::NAN,
            delay_s: f64::NAN,
            planned_miss_m: f64::NAN,
            final_time_s: f64::NAN,
            recovery: None,
            flown_excess_pct: f64::NAN,
            problem: None,
            aim_drop_m: f64::NAN,
            path: ReplanPath::Kept,
            note: String::new(),
        }
    }
}

pub use reentry_schema::{ReplanPath, ReplanStatus};

/// The outcome of one flight.
#[derive(Debug, Clone)]
pub struct FlightOutcome {
    /// How it ended.
    pub status: FlightStatus,
    /// Time it ended, s.
    pub final_time_s: f64,
    /// Final time of the reference active at the end, s.
    pub reference_final_time_s: f64,
    /// Final truth state.
    pub final_state: [f64; 12],
    /// Terminal errors against the active reference's final point.
    pub terminal: TerminalErrors,
    /// Distance of the final point from the replan target, m (NaN without replanning).
    pub target_miss_m: f64,
    /// Path and flow-angle statistics.
    pub path: PathStats,
    /// Standard deviation of the attitude tracking error (α, β, σ) against the guidance
    /// command, deg.
    pub attitude_error_std_deg: [f64; 3],
    /// Largest attitude tracking error (α, β, σ), deg.
    pub attitude_error_max_deg: [f64; 3],
    /// Estimator's C_L and C_D errors at 100 s, %.
    pub cl_error_snapshot_pct: f64,
    /// C_D error at 100 s, %.
    pub cd_error_snapshot_pct: f64,
    /// C_L error at the end, %.
    pub cl_error_end_pct: f64,
    /// C_D error at the end, %.
    pub cd_error_end_pct: f64,
    /// Final factor estimates (d0, d1, d2, l0, l1, l2).
    pub eta_estimate: [f64; 6],
    /// Measurements the filter refused.
    pub filter_rejected: usize,
    /// Command-model re-seeds (vehicle further than the leash from the command).
    pub command_reseeds: usize,
    /// Time the flow-angle commands were held at a limit, s.
    pub command_limited_s: f64,
    /// Time the path guard bounded the flow-angle commands, s.
    pub path_guard_s: f64,
    /// Gain knots solved for the final reference, and how many by the shifted CARE.
    pub gain_knots: usize,
    /// Shifted-CARE knots.
    pub gain_knots_shifted: usize,
    /// Replans.
    pub replans: Vec<ReplanRecord>,
    /// Wall time of the run, s (replans included).
    pub wall_s: f64,
    /// Time history, when asked for.
    pub history: Option<History>,
    /// The truth's factors (as applied).
    pub truth_eta: CoeffFactors,
}

impl FlightOutcome {
    pub(crate) fn new(cfg: &FlightConfig) -> Self {
        Self {
            status: FlightStatus::Completed,
            final_time_s: f64::NAN,
            reference_final_time_s: f64::NAN,
            final_state: [f64::NAN; 12],
            terminal: TerminalErrors::default(),
            target_miss_m: f64::NAN,
            path: PathStats::new(),
            attitude_error_std_deg: [f64::NAN; 3],
            attitude_error_max_deg: [f64::NAN; 3],
            cl_error_snapshot_pct: f64::NAN,
            cd_error_snapshot_pct: f64::NAN,
            cl_error_end_pct: f64::NAN,
            cd_error_end_pct: f64::NAN,
            eta_estimate: [f64::NAN; 6],
            filter_rejected: 0,
            command_reseeds: 0,
            command_limited_s: 0.0,
            path_guard_s: 0.0,
            gain_knots: 0,
            gain_knots_shifted: 0,
            replans: Vec::new(),
            wall_s: 0.0,
            history: None,
            truth_eta: cfg.truth_eta,
        }
    }

    /// Total replan wall time, s.
    pub fn replan_wall_s(&self) -> f64 {
        // A skipped replan has no wall time (0).
        self.replans.iter().map(|r| r.wall_s).sum()
    }

    /// Largest attitude-error standard deviation over α, β and σ, deg.
    pub fn attitude_error_std_max_deg(&self) -> f64 {
        self.attitude_error_std_deg
            .iter()
            .copied()
            .fold(0.0, f64::max)
    }
}

/// The sampled time history of a flight (columns documented in docs/simulation.md).
#[derive(Debug, Clone, Default)]
pub struct History {
    cols: Vec<(&'static str, Vec<f64>)>,
}

impl History {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.cols.first().map_or(0, |c| c.1.len())
    }

    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The columns in file order ([`reentry_schema::flight::history::COLUMNS`]), by name.
    pub fn columns(&self) -> impl Iterator<Item = (&'static str, &[f64])> {
        self.cols.iter().map(|(n, c)| (*n, c.as_slice()))
    }

    /// A column by name.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.cols
            .iter()
            .find(|c| c.0 == name)
            .map(|c| c.1.as_slice())
    }

    fn put(&mut self, i: usize, name: &'static str, v: f64) {
        if self.cols.len() <= i {
            self.cols.push((name, Vec::new()));
        }
        debug_assert_eq!(self.cols[i].0, name);
        self.cols[i].1.push(v);
    }

    /// Append one sample.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn push(
        &mut self,
        v: &Vehicle,
        t: f64,
        x: &[f64; 12],
        x_ref: &[f64; 12],
        cmd: &[f64; 6],
        m_g: &[f64; 3],
        m_c: &[f64; 3],
        delta: &[f64; 3],
        ukf: &CoefficientEstimator,
        truth_eta: &CoeffFactors,
    ) {
        let r0 = v.earth.radius_m;
        let deg = f64::to_degrees;
        let te = TerminalErrors::between(x, x_ref);
        let pq = v.path_quantities(x[idx::R], x[idx::V], x[idx::ALPHA], truth_eta);
        let eta = ukf.factors().to_array();
        let (cl, cd) = ukf.coefficients(x[idx::ALPHA]);
        let vals: [(&'static str, f64); 49] = [
            (h::T_S.name, t),
            (h::ALTITUDE_M.name, x[idx::R] - r0),
            (h::LONGITUDE_DEG.name, deg(x[idx::THETA])),
            (h::LATITUDE_DEG.name, deg(x[idx::PHI])),
            (h::SPEED_MPS.name, x[idx::V]),
            (h::FLIGHT_PATH_DEG.name, deg(x[idx::GAMMA])),
            (h::HEADING_DEG.name, deg(x[idx::PSI])),
            (h::ALPHA_DEG.name, deg(x[idx::ALPHA])),
            (h::BETA_DEG.name, deg(x[idx::BETA])),
            (h::BANK_DEG.name, deg(x[idx::SIGMA])),
            (h::OMEGA_X_DEG_S.name, deg(x[idx::WX])),
            (h::OMEGA_Y_DEG_S.name, deg(x[idx::WY])),
            (h::OMEGA_Z_DEG_S.name, deg(x[idx::WZ])),
            (h::REF_ALTITUDE_M.name, x_ref[idx::R] - r0),
            (h::REF_LONGITUDE_DEG.name, deg(x_ref[idx::THETA])),
            (h::REF_LATITUDE_DEG.name, deg(x_ref[idx::PHI])),
            (h::REF_SPEED_MPS.name, x_ref[idx::V]),
            (h::REF_FLIGHT_PATH_DEG.name, deg(x_ref[idx::GAMMA])),
            (h::REF_HEADING_DEG.name, deg(x_ref[idx::PSI])),
            (h::REF_ALPHA_DEG.name, deg(x_ref[idx::ALPHA])),
            (h::REF_BANK_DEG.name, deg(x_ref[idx::SIGMA])),
            (h::CMD_ALPHA_DEG.name, deg(cmd[0])),
            (h::CMD_BETA_DEG.name, deg(cmd[1])),
            (h::CMD_BANK_DEG.name, deg(cmd[2])),
            (h::ALTITUDE_ERROR_M.name, te.altitude_m),
            (h::POSITION_ERROR_M.name, te.position_m),
            (h::SPEED_ERROR_MPS.name, te.speed_mps),
            (h::FLIGHT_PATH_ERROR_DEG.name, te.flight_path_deg),
            (h::HEADING_ERROR_DEG.name, te.heading_deg),
            (h::GUIDANCE_MX_N_M.name, m_g[0]),
            (h::GUIDANCE_MY_N_M.name, m_g[1]),
            (h::GUIDANCE_MZ_N_M.name, m_g[2]),
            (h::CONTROL_MX_N_M.name, m_c[0]),
            (h::CONTROL_MY_N_M.name, m_c[1]),
            (h::CONTROL_MZ_N_M.name, m_c[2]),
            (h::DEFLECTION_ROLL_DEG.name, deg(delta[0])),
            (h::DEFLECTION_PITCH_DEG.name, deg(delta[1])),
            (h::DEFLECTION_YAW_DEG.name, deg(delta[2])),
            (h::ETA_D0.name, eta[0]),
            (h::ETA_D1.name, eta[1]),
            (h::ETA_D2.name, eta[2]),
            (h::ETA_L0.name, eta[3]),
            (h::ETA_L1.name, eta[4]),
            (h::ETA_L2.name, eta[5]),
            (
                h::CL_ERROR_PCT.name,
                error_pct(cl, v.aero.cl(x[idx::ALPHA], x[idx::V], truth_eta)),
            ),
            (
                h::CD_ERROR_PCT.name,
                error_pct(cd, v.aero.cd(x[idx::ALPHA], x[idx::V], truth_eta)),
            ),
            (h::HEAT_RATE_W_M2.name, pq.heat_rate_w_m2),
            (h::DYNAMIC_PRESSURE_PA.name, pq.dynamic_pressure_pa),
            (h::LOAD_FACTOR.name, pq.load_factor),
        ];
        for (i, (name, val)) in vals.into_iter().enumerate() {
            self.put(i, name, val);
        }
    }
}

/// The error of `estimate` against `truth`, % of the truth.
pub(crate) fn error_pct(estimate: f64, truth: f64) -> f64 {
    100.0 * (estimate - truth) / truth
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(r_m: f64, lon_deg: f64, lat_deg: f64) -> [f64; 12] {
        let mut x = [0.0; 12];
        x[idx::R] = r_m;
        x[idx::THETA] = lon_deg.to_radians();
        x[idx::PHI] = lat_deg.to_radians();
        x
    }

    #[test]
    fn east_and_north_components_add_up_to_the_great_circle_distance() {
        let r = 6_400_000.0;
        let reference = state(r, 50.0, 25.0);
        // Due east along the parallel the bearing is slightly north of 90° (great circle), due
        // north along the meridian it is exactly 0°.
        let north = TerminalErrors::between(&state(r, 50.0, 25.01), &reference);
        assert!((north.north_m - r * 0.01f64.to_radians()).abs() < 1e-6);
        assert!(north.east_m.abs() < 1e-9);
        let west = TerminalErrors::between(&state(r, 49.99, 25.0), &reference);
        assert!(west.east_m < 0.0 && west.east_m.abs() > 0.999 * west.position_m);
        for (lon, lat) in [(50.02, 24.97), (49.9, 25.1), (50.3, 25.3)] {
            let e = TerminalErrors::between(&state(r, lon, lat), &reference);
            let h = e.east_m.hypot(e.north_m);
            assert!((h - e.position_m).abs() < 1e-9 * e.position_m);
            // Small offsets: the local flat-earth components agree to second order.
            let east_flat = r * 25f64.to_radians().cos() * (lon - 50.0f64).to_radians();
            let north_flat = r * (lat - 25.0f64).to_radians();
            let tol = 0.01 * e.position_m;
            assert!((e.east_m - east_flat).abs() < tol, "{e:?} vs {east_flat}");
            assert!(
                (e.north_m - north_flat).abs() < tol,
                "{e:?} vs {north_flat}"
            );
        }
    }
}

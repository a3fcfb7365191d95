//! What a flight's settings may be: the bound of every number ([`FLIGHT_BOUNDS`], printed by
//! docs/campaigns.md) and the checks between settings, all run before a flight or a campaign
//! starts.

use super::config::FlightConfig;
use crate::input::{Bound, Invalid, Validate};

impl FlightConfig {
    /// The checks between the flight and the mission it flies: the entry must lie inside the
    /// envelope (else every run ends at its first step), and what the flight schedules must
    /// fall before the mission's latest final time.
    pub fn validate_against(
        &self,
        mission: &crate::trajectory::mission::Mission,
    ) -> Result<(), Invalid> {
        let env = &self.envelope;
        let entry_m = mission.initial.altitude_m + self.initial_offset.altitude_m;
        if !(env.altitude_min_m..=env.altitude_max_m).contains(&entry_m) {
            return Err(Invalid::new(
                "envelope.altitude_max_m",
                format!(
                    "the envelope {}…{} m must hold the entry altitude {entry_m} m",
                    env.altitude_min_m, env.altitude_max_m
                ),
            ));
        }
        let entry_mps = mission.initial.speed_mps + self.initial_offset.speed_mps;
        if entry_mps <= env.speed_min_mps {
            return Err(Invalid::new(
                "envelope.speed_min_mps",
                format!("must lie below the entry speed {entry_mps} m/s"),
            ));
        }
        let latest_s = mission.planner.final_time_max_s;
        let mut times = vec![("estimate_snapshot_s", self.estimate_snapshot_s)];
        if let Some(p) = &self.replan.scheduled {
            times.push(("replan.scheduled.start_s", p.start_s));
        }
        for (key, t) in times {
            if t > latest_s {
                return Err(Invalid::new(
                    key,
                    format!(
                        "{t} s lies beyond the flight's end (the mission's final_time_max_s, {latest_s} s)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Each bounded setting of the flight with its value, keyed as in [`FLIGHT_BOUNDS`] (the
    /// optional tables' keys only when the table is given).
    pub fn bounded(&self) -> Vec<(&'static str, f64)> {
        let o = &self.initial_offset;
        let (env, r, s, g) = (
            &self.envelope,
            &self.rates,
            &self.attitude_sensor,
            &self.guidance,
        );
        let rs = &self.replan;
        let mut v = vec![
            ("truth_density_factor", self.truth_density_factor),
            ("initial_offset.altitude_m", o.altitude_m),
            ("initial_offset.longitude_deg", o.longitude_deg),
            ("initial_offset.latitude_deg", o.latitude_deg),
            ("initial_offset.speed_mps", o.speed_mps),
            ("initial_offset.flight_path_deg", o.flight_path_deg),
            ("initial_offset.heading_deg", o.heading_deg),
            ("envelope.altitude_min_m", env.altitude_min_m),
            ("envelope.altitude_max_m", env.altitude_max_m),
            ("envelope.speed_min_mps", env.speed_min_mps),
            ("estimate_snapshot_s", self.estimate_snapshot_s),
            ("history_hz", self.history_hz),
            ("rates.control_hz", r.control_hz),
            ("rates.guidance_hz", r.guidance_hz),
            ("attitude_sensor.angle_sigma_deg", s.angle_sigma_deg),
            ("attitude_sensor.rate_sigma_deg_s", s.rate_sigma_deg_s),
            ("guidance.knot_spacing_s", g.knot_spacing_s),
            ("guidance.moment_margin", g.moment_margin),
            ("guidance.leash_deg", g.leash_deg),
            ("guidance.limit_margin_deg", g.limit_margin_deg),
            ("replan.limit_margin_deg", rs.limit_margin_deg),
            ("replan.iteration_s", rs.iteration_s),
            ("replan.max_start_excess_pct", rs.max_start_excess_pct),
            ("replan.target.altitude_m", rs.target.altitude_m),
            ("replan.target.longitude_deg", rs.target.longitude_deg),
            ("replan.target.latitude_deg", rs.target.latitude_deg),
            ("replan.terminal.speed_mps", rs.terminal.speed_mps),
            (
                "replan.terminal.flight_path_deg",
                rs.terminal.flight_path_deg,
            ),
        ];
        if let Some(f) = &self.failure {
            v.extend([
                ("failure.axis", f.axis as f64),
                ("failure.from_s", f.from_s),
                ("failure.effectiveness", f.effectiveness),
            ]);
        }
        if let Some(n) = rs.max_iterations {
            v.push(("replan.max_iterations", n as f64));
        }
        if let Some(p) = &rs.scheduled {
            v.extend([
                ("replan.scheduled.start_s", p.start_s),
                ("replan.scheduled.switch_s", p.switch_s),
            ]);
        }
        if let Some(e) = &rs.event {
            v.extend([
                ("replan.event.threshold", e.threshold),
                ("replan.event.significance", e.significance),
                ("replan.event.earliest_s", e.earliest_s),
                ("replan.event.check_interval_s", e.check_interval_s),
                ("replan.event.min_interval_s", e.min_interval_s),
                ("replan.event.min_remaining_s", e.min_remaining_s),
                ("replan.event.window_s", e.window_s),
                ("replan.event.max_replans", e.max_replans as f64),
                ("replan.event.altitude_error_m", e.altitude_error_m),
                ("replan.event.speed_error_mps", e.speed_error_mps),
            ]);
        }
        if let Some(e) = &rs.energy_reserve {
            v.extend([
                ("replan.energy_reserve.speed_mps", e.speed_mps),
                (
                    "replan.energy_reserve.release_below_mps",
                    e.release_below_mps,
                ),
                ("replan.energy_reserve.caution_sigma", e.caution_sigma),
            ]);
        }
        if let Some(f) = &rs.fallback {
            v.extend([
                ("replan.fallback.first_drop_m", f.first_drop_m),
                ("replan.fallback.max_drop_m", f.max_drop_m),
            ]);
        }
        v
    }

    /// The checks between settings: orderings, divisibility, boxes that margins must leave
    /// non-empty, and the replanning's cost budget.
    fn validate_relations(&self) -> Result<(), Invalid> {
        let env = &self.envelope;
        if env.altitude_max_m <= env.altitude_min_m {
            return Err(Invalid::new(
                "envelope.altitude_max_m",
                format!(
                    "must exceed altitude_min_m ({} m), got {} m",
                    env.altitude_min_m, env.altitude_max_m
                ),
            ));
        }
        let r = &self.rates;
        divides(r.control_hz, r.guidance_hz).map_err(|m| Invalid::new("rates.guidance_hz", m))?;
        divides(r.control_hz, self.estimator.rate_hz)
            .map_err(|m| Invalid::new("estimator.rate_hz", m))?;
        if self.history_hz > r.control_hz {
            return Err(Invalid::new(
                "history_hz",
                format!(
                    "must not exceed the control rate {} Hz, got {}",
                    r.control_hz, self.history_hz
                ),
            ));
        }
        self.validate_margins()?;
        let rs = &self.replan;
        if let Some(p) = &rs.scheduled
            && !(p.start_s..=p.start_s + MAX_SWITCH_DELAY_S).contains(&p.switch_s)
        {
            return Err(Invalid::new(
                "replan.scheduled.switch_s",
                format!(
                    "must lie within start_s…start_s + {MAX_SWITCH_DELAY_S} s ({}…{} s), got {}",
                    p.start_s,
                    p.start_s + MAX_SWITCH_DELAY_S,
                    p.switch_s
                ),
            ));
        }
        if let Some(e) = &rs.event
            && e.min_interval_s < e.window_s
        {
            return Err(Invalid::new(
                "replan.event.min_interval_s",
                format!(
                    "must be at least window_s ({} s): a replan starts only after the one before has switched, got {}",
                    e.window_s, e.min_interval_s
                ),
            ));
        }
        if let Some(f) = &rs.fallback {
            // Every aim stays above the planner's 10 km altitude floor (its state bound).
            let deepest_m = rs.target.altitude_m - 10_000.0;
            if f.max_drop_m < f.first_drop_m || f.max_drop_m > deepest_m {
                return Err(Invalid::new(
                    "replan.fallback.max_drop_m",
                    format!(
                        "must lie within first_drop_m…target altitude − 10 km ({}…{deepest_m} m): the planner's altitude floor is 10 km, got {}",
                        f.first_drop_m, f.max_drop_m
                    ),
                ));
            }
        }
        let budget_s = rs.planner.time_limit_s;
        if rs.enabled() && budget_s.is_finite() && budget_s > MAX_REPLAN_TIME_LIMIT_S {
            return Err(Invalid::new(
                "replan.planner.time_limit_s",
                format!(
                    "must be at most {MAX_REPLAN_TIME_LIMIT_S} s in a flight, or inf (none: the iteration caps bound a replan; docs/campaigns.md), got {budget_s}"
                ),
            ));
        }
        Ok(())
    }

    /// The flow-angle margins of the command and of the replans must leave each of the
    /// vehicle's α, β and σ boxes a width of at least [`MIN_BOX_WIDTH_DEG`].
    fn validate_margins(&self) -> Result<(), Invalid> {
        let l = &self.vehicle.limits;
        let (alpha_w, beta_w, bank_w) = (
            l.alpha_max_deg - l.alpha_min_deg,
            2.0 * l.beta_max_deg,
            2.0 * l.bank_max_deg,
        );
        for (key, m, boxes) in [
            (
                "guidance.limit_margin_deg",
                self.guidance.limit_margin_deg,
                [alpha_w, beta_w, bank_w],
            ),
            // The replans shrink α and σ only (the planner holds β near 0 on its own).
            (
                "replan.limit_margin_deg",
                self.replan.limit_margin_deg,
                [alpha_w, bank_w, bank_w],
            ),
        ] {
            let narrowest = boxes.iter().copied().fold(f64::INFINITY, f64::min);
            if narrowest - 2.0 * m < MIN_BOX_WIDTH_DEG {
                return Err(Invalid::new(
                    key,
                    format!(
                        "{m}° on both sides leaves the vehicle's narrowest flow-angle box ({narrowest}° wide) less than {MIN_BOX_WIDTH_DEG}°"
                    ),
                ));
            }
        }
        Ok(())
    }
}

impl Validate for FlightConfig {
    /// Check everything before a run; the error names the field by its dotted path. Every
    /// number is checked against its bound in [`FLIGHT_BOUNDS`] (or its block's own table),
    /// then the settings that bound each other.
    fn validate(&self) -> Result<(), Invalid> {
        self.vehicle.validate_at("vehicle")?;
        self.truth_eta.validate_at("truth_eta")?;
        crate::input::check_bounds(FLIGHT_BOUNDS, &self.bounded())?;
        let blocks: [(&str, &dyn Validate); 6] = [
            ("estimator", &self.estimator),
            ("guidance.weights", &self.guidance.weights),
            ("guidance.terminal_weights", &self.guidance.terminal_weights),
            ("guidance.path_guard", &self.guidance.path_guard),
            ("control", &self.control),
            ("replan.planner", &self.replan.planner),
        ];
        for (key, block) in blocks {
            block.validate_at(key)?;
        }
        self.validate_relations()
    }
}

/// Longest delay between a scheduled replan's start and its switch, s: the solve's window.
pub const MAX_SWITCH_DELAY_S: f64 = 600.0;

/// Largest finite wall-time budget of one replan's plan in a flight, s (a budget is optional:
/// the iteration caps bound a replan's work without one).
pub const MAX_REPLAN_TIME_LIMIT_S: f64 = 60.0;

/// Narrowest flow-angle box, deg, a margin may leave for the commands and the replans.
pub const MIN_BOX_WIDTH_DEG: f64 = 2.0;

/// Latest time of anything a flight schedules, s: the planner's largest final time.
const LATEST_S: f64 = 20_000.0;

/// The range of every numeric setting of a flight (keys relative to `[flight]`; the blocks'
/// own tables add theirs: [`crate::estimation::EstimatorSettings::BOUNDS`],
/// [`crate::guidance::LqrWeights::BOUNDS`], [`crate::guidance::PathGuardSettings::BOUNDS`],
/// [`crate::control::SmcGains::BOUNDS`], and the planner's checks).
/// docs/campaigns.md prints this table; a test keeps the two the same.
pub const FLIGHT_BOUNDS: &[Bound] = &[
    Bound::closed(
        "truth_density_factor",
        0.1,
        10.0,
        "the truth's air within a decade of the model's",
    ),
    Bound::closed(
        "initial_offset.altitude_m",
        -10_000.0,
        10_000.0,
        "an entry dispersion, not another mission",
    ),
    Bound::closed(
        "initial_offset.longitude_deg",
        -5.0,
        5.0,
        "an entry dispersion, not another mission",
    ),
    Bound::closed(
        "initial_offset.latitude_deg",
        -5.0,
        5.0,
        "an entry dispersion, not another mission",
    ),
    Bound::closed(
        "initial_offset.speed_mps",
        -1000.0,
        1000.0,
        "an entry dispersion, not another mission",
    ),
    Bound::closed(
        "initial_offset.flight_path_deg",
        -10.0,
        10.0,
        "an entry dispersion, not another mission",
    ),
    Bound::closed(
        "initial_offset.heading_deg",
        -30.0,
        30.0,
        "an entry dispersion, not another mission",
    ),
    Bound::closed(
        "envelope.altitude_min_m",
        0.0,
        100_000.0,
        "below it the flight is over; above altitude_min_m, it must hold the entry",
    ),
    Bound::closed(
        "envelope.altitude_max_m",
        1000.0,
        1_000_000.0,
        "above altitude_min_m; it must hold the entry",
    ),
    Bound::closed(
        "envelope.speed_min_mps",
        0.0,
        8000.0,
        "it must hold the entry speed",
    ),
    Bound::closed(
        "estimate_snapshot_s",
        0.0,
        LATEST_S,
        "within the flight (a campaign: within the mission's final_time_max_s)",
    ),
    Bound::closed("history_hz", 0.0, 1000.0, "at most the control rate"),
    Bound::closed(
        "rates.control_hz",
        10.0,
        1000.0,
        "above the 5 Hz actuators' Nyquist rate; beyond 1 kHz a flight costs 20× the default for nothing measured",
    ),
    Bound::closed(
        "rates.guidance_hz",
        0.1,
        1000.0,
        "it must divide the control rate",
    ),
    Bound::closed(
        "attitude_sensor.angle_sigma_deg",
        0.0,
        1.0,
        "an inertial unit's noise",
    ),
    Bound::closed(
        "attitude_sensor.rate_sigma_deg_s",
        0.0,
        1.0,
        "an inertial unit's noise",
    ),
    Bound::closed(
        "guidance.knot_spacing_s",
        0.1,
        100.0,
        "the gain schedule's grid: finer costs a Riccati solve a knot",
    ),
    Bound::above(
        "guidance.moment_margin",
        0.0,
        10.0,
        "a multiple of the planning moment bounds",
    ),
    Bound::closed("guidance.leash_deg", 0.01, 90.0, "a flow-angle error"),
    Bound::closed(
        "guidance.limit_margin_deg",
        0.0,
        10.0,
        "it must leave every flow-angle box 2° wide",
    ),
    Bound::closed(
        "replan.limit_margin_deg",
        0.0,
        10.0,
        "it must leave every flow-angle box 2° wide",
    ),
    Bound::closed(
        "replan.iteration_s",
        0.0,
        10.0,
        "a flight computer's time per SCP iteration (0: instantaneous)",
    ),
    Bound::closed(
        "replan.max_iterations",
        1.0,
        10_000.0,
        "SCP iterations of one replan over all its solves",
    ),
    Bound::closed(
        "replan.max_start_excess_pct",
        0.0,
        f64::INFINITY,
        "a path-limit excess, % of the planning limit (∞: never skipped)",
    ),
    Bound::closed(
        "replan.target.altitude_m",
        10_000.0,
        90_000.0,
        "the planner's altitude box",
    ),
    Bound::closed("replan.target.longitude_deg", -360.0, 360.0, "a longitude"),
    Bound::closed(
        "replan.target.latitude_deg",
        -85.0,
        85.0,
        "the spherical states are singular at the poles",
    ),
    Bound::closed(
        "replan.terminal.speed_mps",
        300.0,
        8000.0,
        "the planner's speed box",
    ),
    Bound::closed(
        "replan.terminal.flight_path_deg",
        -45.0,
        30.0,
        "the planner's flight-path box",
    ),
    Bound::closed("failure.axis", 0.0, 2.0, "0 roll, 1 pitch, 2 yaw"),
    Bound::closed("failure.from_s", 0.0, LATEST_S, "within the flight"),
    Bound::closed(
        "failure.effectiveness",
        0.0,
        1.0,
        "a share of the surfaces' authority",
    ),
    Bound::closed(
        "replan.scheduled.start_s",
        0.0,
        LATEST_S,
        "within the flight",
    ),
    Bound::closed(
        "replan.scheduled.switch_s",
        0.0,
        LATEST_S,
        "within start_s…start_s + 600 s",
    ),
    Bound::closed(
        "replan.event.threshold",
        1e-6,
        10.0,
        "a relative coefficient drift",
    ),
    Bound::closed(
        "replan.event.significance",
        0.0,
        100.0,
        "standard deviations of an estimate",
    ),
    Bound::closed(
        "replan.event.earliest_s",
        0.0,
        LATEST_S,
        "within the flight",
    ),
    Bound::closed(
        "replan.event.check_interval_s",
        1.0,
        1000.0,
        "a check costs a sweep of the reference",
    ),
    Bound::closed(
        "replan.event.min_interval_s",
        10.0,
        LATEST_S,
        "at least window_s: the replan budget",
    ),
    Bound::closed(
        "replan.event.min_remaining_s",
        0.0,
        LATEST_S,
        "within the flight",
    ),
    Bound::closed(
        "replan.event.window_s",
        1.0,
        MAX_SWITCH_DELAY_S,
        "the solve's window",
    ),
    Bound::closed("replan.event.max_replans", 0.0, 20.0, "the replan budget"),
    Bound::closed(
        "replan.event.altitude_error_m",
        100.0,
        f64::INFINITY,
        "∞: off",
    ),
    Bound::closed("replan.event.speed_error_mps", 1.0, f64::INFINITY, "∞: off"),
    Bound::closed(
        "replan.energy_reserve.caution_sigma",
        0.0,
        3.0,
        "a multiple of the estimator's σ (0: the estimates themselves)",
    ),
    Bound::closed(
        "replan.energy_reserve.speed_mps",
        0.0,
        500.0,
        "a share of the 760 m/s terminal speed",
    ),
    Bound::closed(
        "replan.energy_reserve.release_below_mps",
        300.0,
        8000.0,
        "the planner's speed box",
    ),
    Bound::closed(
        "replan.fallback.first_drop_m",
        100.0,
        80_000.0,
        "at most max_drop_m",
    ),
    Bound::closed(
        "replan.fallback.max_drop_m",
        100.0,
        80_000.0,
        "at most the target altitude − 10 km, the planner's floor",
    ),
];

/// `fast` must be an integer multiple of `slow`.
fn divides(fast: f64, slow: f64) -> Result<(), String> {
    let ratio = fast / slow;
    if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-9 {
        return Err(format!(
            "{slow} Hz must divide the control rate {fast} Hz a whole number of times"
        ));
    }
    Ok(())
}

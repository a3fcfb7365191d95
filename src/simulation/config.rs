//! What one closed-loop flight is: the truth, the sensors, the loop's rates and gains, an
//! optional actuator failure and the replanning policy. Every field has a default; the
//! defaults are the paper's normal case.

use crate::control::SmcGains;
use crate::dynamics::idx;
use crate::estimation::EstimatorSettings;
use crate::guidance::{LqrWeights, PathGuardSettings};
use crate::input::Validate;
pub use crate::sensors::AttitudeSensor;
use crate::trajectory::glide::TerminalConditions;
use crate::trajectory::planner::PlannerSettings;
use crate::vehicle::{CoeffFactors, Vehicle};
use serde::{Deserialize, Serialize};

/// A closed-loop flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlightConfig {
    /// The vehicle as guidance, control, estimator and planner believe it.
    pub vehicle: Vehicle,
    /// The truth's coefficient factors η (1 = the model is right).
    pub truth_eta: CoeffFactors,
    /// The truth's air density as a multiple of the model's (1 = the model is right).
    pub truth_density_factor: f64,
    /// Offsets of the truth's initial point-mass state from the reference's initial state.
    pub initial_offset: InitialOffset,
    /// Loop rates.
    pub rates: LoopRates,
    /// Navigation sensors and the coefficient estimator (its rate is the filter's rate).
    pub estimator: EstimatorSettings,
    /// Attitude sensor noise.
    pub attitude_sensor: AttitudeSensor,
    /// LQR guidance.
    pub guidance: GuidanceSettings,
    /// Sliding-mode attitude control.
    pub control: SmcGains,
    /// Optional loss of effectiveness on one axis.
    pub failure: Option<ActuatorFailure>,
    /// Online trajectory regeneration.
    pub replan: ReplanSettings,
    /// Where a flight is over: the truth below or above these altitudes or slower than this.
    pub envelope: Envelope,
    /// Time of the estimator snapshot, s: the outcome's C_L and C_D errors then (the run
    /// table's `cl_error_snapshot_pct` and `cd_error_snapshot_pct`, after the paper's
    /// section 4.3, at 100 s by default).
    pub estimate_snapshot_s: f64,
    /// Time-history sampling rate, Hz (0: no history).
    pub history_hz: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Keep each replan's problem in its record ([`ReplanRecord::problem`](super::ReplanRecord)),
    /// to capture planner test cases from real flights; recording does not change the flight.
    pub record_replan_problems: bool,
}

impl Default for FlightConfig {
    fn default() -> Self {
        Self {
            vehicle: Vehicle::default(),
            truth_eta: CoeffFactors::NOMINAL,
            truth_density_factor: 1.0,
            initial_offset: InitialOffset::default(),
            rates: LoopRates::default(),
            estimator: EstimatorSettings::default(),
            attitude_sensor: AttitudeSensor::default(),
            guidance: GuidanceSettings::default(),
            control: SmcGains::default(),
            failure: None,
            replan: ReplanSettings::default(),
            envelope: Envelope::default(),
            estimate_snapshot_s: 100.0,
            history_hz: 1.0,
            record_replan_problems: false,
            seed: 1,
        }
    }
}

/// The flight envelope: outside it the vehicle has left any meaningful flight and the run is
/// over (`failed`, "left the envelope").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Envelope {
    /// Lowest altitude, m.
    pub altitude_min_m: f64,
    /// Highest altitude, m.
    pub altitude_max_m: f64,
    /// Lowest speed, m/s.
    pub speed_min_mps: f64,
}

impl Default for Envelope {
    fn default() -> Self {
        Self {
            altitude_min_m: 5_000.0,
            altitude_max_m: 150_000.0,
            speed_min_mps: 100.0,
        }
    }
}

/// Offsets of the truth's initial state (dispersions land here).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialOffset {
    /// Altitude, m.
    pub altitude_m: f64,
    /// Longitude, deg.
    pub longitude_deg: f64,
    /// Latitude, deg.
    pub latitude_deg: f64,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// Flight-path angle, deg.
    pub flight_path_deg: f64,
    /// Heading, deg.
    pub heading_deg: f64,
}

/// Rates of the loop's parts. The truth is integrated with the control period.
///
/// Control at 50 Hz is ten times the actuators' 5 Hz bandwidth; at 100 Hz the terminal errors
/// and the attitude error change by less than 2 m and 0.0003° (measured, docs/simulation.md)
/// for twice the cost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopRates {
    /// Attitude control (SMC) and truth integration, Hz.
    pub control_hz: f64,
    /// LQR guidance, Hz; must divide the control rate.
    pub guidance_hz: f64,
}

impl Default for LoopRates {
    fn default() -> Self {
        Self {
            control_hz: 50.0,
            guidance_hz: 10.0,
        }
    }
}

/// How the LQR gains are scheduled along the reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GainMode {
    /// The paper's eq. 26: the CARE of the model frozen at knots along the reference.
    Frozen,
    /// The Riccati differential equation integrated backward along the reference with a
    /// terminal weight (see [`crate::guidance::lqr::GainTable`]).
    FiniteHorizon,
}

/// Guidance settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuidanceSettings {
    /// Bryson's-rule weights.
    pub weights: LqrWeights,
    /// Gain scheduling.
    pub gain_mode: GainMode,
    /// Terminal weight Q_f of the finite-horizon LQR, by Bryson's rule (its moment entries
    /// are unused).
    pub terminal_weights: LqrWeights,
    /// Spacing of the gain-schedule knots (frozen) or of the Riccati integration grid
    /// (finite horizon) along the reference, s.
    pub knot_spacing_s: f64,
    /// Use the estimator's coefficient factors in guidance and control (else the model's
    /// nominal ones, as a guidance without estimation would).
    pub use_estimates: bool,
    /// The guidance moment is held inside this multiple of the planning moment bounds.
    pub moment_margin: f64,
    /// Re-seed the command model from the measured attitude beyond this error, deg.
    pub leash_deg: f64,
    /// The flow-angle commands are held this far inside the vehicle's α, β and σ limits, deg.
    pub limit_margin_deg: f64,
    /// The path guard: bank and AOA bounds that keep the heating rate, dynamic pressure and
    /// load factor inside their limits, with priority over tracking (docs/guidance.md).
    pub path_guard: PathGuardSettings,
}

impl Default for GuidanceSettings {
    /// The paper's weights but for two, both measured on the dispersion campaign (shard 0/5,
    /// 200 runs, docs/guidance.md): a flight-path error of 0.3° instead of 0.1° (at 0.1° the
    /// LQR holds γ on the reference rather than spend it on an altitude error, and a flight
    /// that lacks energy late sinks 0.5–1 km below it at unchanged speed; the heading stays at
    /// 0.1°, looser it lost flights to cross-range corrections after late switches), and a
    /// terminal radius of 5 m instead of 20 m (an energy error at the end then goes more into
    /// the speed, whose tolerance is wider: p90 of the final altitude error 326 m → 119 m, of
    /// the speed error 0.33 → 0.92 m/s; 192 → 196 successes of 200).
    fn default() -> Self {
        Self {
            weights: LqrWeights {
                flight_path_deg: Some(0.3),
                ..LqrWeights::default()
            },
            gain_mode: GainMode::FiniteHorizon,
            terminal_weights: LqrWeights {
                radius_m: 5.0,
                position_m: 20.0,
                speed_mps: 0.1,
                ..LqrWeights::default()
            },
            knot_spacing_s: 1.0,
            use_estimates: true,
            moment_margin: 1.5,
            leash_deg: 2.0,
            limit_margin_deg: 1.0,
            path_guard: PathGuardSettings::default(),
        }
    }
}

/// Loss of effectiveness of one axis's control surfaces from a given time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorFailure {
    /// Axis: 0 roll, 1 pitch, 2 yaw.
    pub axis: usize,
    /// Onset, s.
    pub from_s: f64,
    /// Remaining effectiveness, 0…1.
    pub effectiveness: f64,
}

/// The paper's replanning (section 4.4): take the state at `start_s`, switch to the new
/// reference at `switch_s`, or as soon as the solve has finished if it takes longer (the delay
/// is recorded).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScheduledReplan {
    /// Time of the state the solve starts from, s.
    pub start_s: f64,
    /// Time of the switch, s.
    pub switch_s: f64,
}

/// An energy reserve carried through the flight's middle: replans that start above
/// `release_below_mps` aim at the terminal speed plus `speed_mps`, and one replan when the
/// speed falls below `release_below_mps` (where the low-speed coefficient terms η_D2 and η_L2
/// act and the estimator sees them) aims at the terminal speed itself. A replan that cannot
/// reach its target with the reserve is solved again without it. The reserve can also be
/// kept in the factors the replans plan with (`caution_sigma`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnergyReserve {
    /// Extra terminal speed of the replans before the release, m/s.
    pub speed_mps: f64,
    /// Speed below which the reserve is released, m/s.
    pub release_below_mps: f64,
    /// Caution of the factors the replans before the release plan with, a multiple of the
    /// estimator's σ (0, the default: the estimates themselves). Such a replan plans with
    /// the estimates moved, within the filter's covariance, towards the lower lift-to-drag
    /// ratio along the rest of the flight by this many standard deviations of that ratio
    /// (`cautious_factors` in the replanning module). Terms the filter has seen (the
    /// high-speed, high-α ones) hardly move, so the reference stays true to the vehicle it
    /// flies; terms it has not (C_L2 and C_D2, which act at low speed) move by up to this
    /// many of their σ, so the plan keeps the energy a lower late lift-to-drag ratio would
    /// need, and the release replan, planned with the estimates, spends what is left.
    #[serde(default)]
    pub caution_sigma: f64,
}

/// The fallback of a replan whose target is out of reach (its solve stalled): the nearest
/// reachable point over the target, found by aiming `first_drop_m` below the target's
/// altitude, then twice as far, and so on up to `max_drop_m`; the first aim that converges is
/// flown, so the flight keeps a reference it can follow instead of one it cannot reach.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplanFallback {
    /// First drop of the aimed altitude below the target's, m.
    pub first_drop_m: f64,
    /// Largest drop tried, m.
    pub max_drop_m: f64,
}

/// Event-driven replanning: replan when the coefficients the active reference was planned
/// with no longer predict, along the rest of that reference, what the estimator now believes.
///
/// Only factors whose estimate has moved significantly (more than `significance` of its
/// standard deviations from the planned value) count, so an unobservable factor wandering
/// inside its uncertainty triggers nothing. The drift is the largest relative change of C_L or
/// C_D over the remaining reference's (α, V) samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EventReplan {
    /// Relative coefficient drift that triggers a replan.
    pub threshold: f64,
    /// Significance of a factor change, in standard deviations of its estimate.
    pub significance: f64,
    /// First check, s (give the estimator time to settle).
    pub earliest_s: f64,
    /// Check interval, s.
    pub check_interval_s: f64,
    /// Minimum time between the starts of two replans, s.
    pub min_interval_s: f64,
    /// No replan with less than this left on the active reference, s.
    pub min_remaining_s: f64,
    /// Window the solve is given before the switch, s.
    pub window_s: f64,
    /// Largest number of event-driven replans.
    pub max_replans: usize,
    /// Also replan when the estimated altitude is further than this from the active
    /// reference's, m (∞: never): a flight that has left its reference by that much flies a
    /// reference it may no longer reach, whatever the coefficients say.
    pub altitude_error_m: f64,
    /// Also replan when the estimated speed is further than this from the active
    /// reference's, m/s (∞: never): a flight that has fallen behind its reference in energy
    /// cannot catch it up (no thrust), and chasing the reference's position would make it
    /// trade altitude for speed.
    pub speed_error_mps: f64,
}

impl Default for EventReplan {
    fn default() -> Self {
        Self {
            threshold: 0.01,
            significance: 3.0,
            earliest_s: 150.0,
            check_interval_s: 10.0,
            min_interval_s: 100.0,
            min_remaining_s: 200.0,
            window_s: 10.0,
            max_replans: 3,
            altitude_error_m: f64::INFINITY,
            speed_error_mps: f64::INFINITY,
        }
    }
}

/// Online trajectory regeneration: when, where to, and how. The two triggers compose: the
/// paper's scheduled replan and event-driven ones.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplanSettings {
    /// The paper's scheduled replan, if any.
    pub scheduled: Option<ScheduledReplan>,
    /// Event-driven replans, if any.
    pub event: Option<EventReplan>,
    /// Target of the regenerated trajectory (J_GPM2).
    pub target: Target,
    /// Terminal speed and flight-path angle of the regenerated trajectory.
    pub terminal: TerminalConditions,
    /// Margin inside the vehicle's α and σ limits the online planner keeps, deg: the limits
    /// bind at the collocation points only, and the interpolated reference and the tracking
    /// around it need room.
    pub limit_margin_deg: f64,
    /// Plan from the state predicted at the switch instead of the state at the replan's
    /// start (the paper's policy, the default). The prediction carries the tracking error
    /// at the start along the active reference to the switch time: the vehicle keeps
    /// flying that reference during the solve, so at the switch it stands at the new
    /// reference's first point instead of one window late on it.
    pub plan_from_switch: bool,
    /// The flight computer's time per SCP iteration of a replan, s: a replan's reference is
    /// available `iterations × iteration_s` after its start (and switched to then if that is
    /// later than its switch time). Charged by iterations, not by the simulating machine's
    /// wall time, so that a flight is the same on every machine, at every load and in its
    /// replay. 0.15 s is one core of the development machine (0.12–0.25 s an iteration
    /// measured over dispersed replans, 12-state and 3-DOF together).
    pub iteration_s: f64,
    /// An energy reserve until the low-speed coefficients are seen, if any.
    pub energy_reserve: Option<EnergyReserve>,
    /// Where a replan whose target is out of reach aims instead, if anywhere.
    pub fallback: Option<ReplanFallback>,
    /// Largest path-limit excess a replan may start from, % of the planning limit (its
    /// record's `start_path_excess_pct`); a start beyond it is not planned from (skipped).
    /// A vehicle that far beyond a limit has left its corridor: it has failed under hard
    /// limits, and no plan brings heating or dynamic pressure down by half within the
    /// recovery window (that takes a climb of about 10 km, or most of the speed). In the
    /// 1000-run dispersion campaign no flight that succeeds starts a replan more than 7 %
    /// over; the ones that start 170–1500 % over are vehicles diving out of the envelope, whose
    /// replans each spent 7–60 s to stall (docs/simulation.md, session 22). ∞: never skipped.
    pub max_start_excess_pct: f64,
    /// Most SCP iterations one replan spends over all its solves (both stages of each, the
    /// solve again through both stages after a stalled reseed, the release of the energy
    /// reserve, each aim of the fallback): a solve with none left is not started, and one
    /// that reaches it ends `iteration_limit`; the replan then ends with what it has. A bound
    /// on the flight computer's time a replan takes (`iterations × iteration_s`). None: no
    /// bound beyond each stage's `max_iterations`.
    pub max_iterations: Option<usize>,
    /// Planner settings of the online problem; keys left out keep their online values
    /// ([`PlannerSettings::online`]), not the offline ones.
    #[serde(deserialize_with = "online_planner")]
    pub planner: PlannerSettings,
}

impl Default for ReplanSettings {
    fn default() -> Self {
        Self {
            scheduled: None,
            event: None,
            target: Target::default(),
            terminal: TerminalConditions::default(),
            limit_margin_deg: 1.0,
            plan_from_switch: false,
            iteration_s: 0.15,
            energy_reserve: None,
            fallback: None,
            max_start_excess_pct: 100.0,
            max_iterations: None,
            planner: PlannerSettings::online(),
        }
    }
}

/// A `[replan.planner]` table on top of the online settings: a table that sets one key must
/// not silently take the offline mesh, iteration cap and (missing) time budget for the rest.
fn online_planner<'de, D: serde::Deserializer<'de>>(d: D) -> Result<PlannerSettings, D::Error> {
    use serde::de::Error;
    let given = toml::Table::deserialize(d)?;
    let mut table = toml::Table::try_from(PlannerSettings::online()).map_err(D::Error::custom)?;
    table.extend(given);
    table.try_into().map_err(D::Error::custom)
}

impl ReplanSettings {
    /// True if any replanning is configured.
    pub fn enabled(&self) -> bool {
        self.scheduled.is_some() || self.event.is_some()
    }
}

/// A target point of J_GPM2. The default is the paper's (50° E, 25° N, 30 km).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Target {
    /// Altitude, m.
    pub altitude_m: f64,
    /// Longitude, deg.
    pub longitude_deg: f64,
    /// Latitude, deg.
    pub latitude_deg: f64,
}

impl Default for Target {
    fn default() -> Self {
        Self {
            altitude_m: 30_000.0,
            longitude_deg: 50.0,
            latitude_deg: 25.0,
        }
    }
}

impl FlightConfig {
    /// Read and validate a flight configuration (TOML; every field not given keeps the
    /// default of the paper's normal case). Errors name file, line and key.
    pub fn from_toml(file: &str, text: &str) -> Result<Self, crate::input::ConfigError> {
        let c: FlightConfig = crate::input::parse_toml(file, text)?;
        c.validate()
            .map_err(|e| crate::input::ConfigError::from_invalid(file, text, e))?;
        Ok(c)
    }

    /// The truth's vehicle: the model's with the truth's air density.
    pub fn truth_vehicle(&self) -> Vehicle {
        let mut v = self.vehicle;
        v.atmosphere.rho0_kg_m3 *= self.truth_density_factor;
        v
    }

    /// The truth's initial point-mass state: the reference's plus the offsets.
    pub fn truth_initial(&self, reference_x0: &[f64; 12]) -> [f64; 12] {
        let o = &self.initial_offset;
        let mut x = *reference_x0;
        x[idx::R] += o.altitude_m;
        x[idx::THETA] += o.longitude_deg.to_radians();
        x[idx::PHI] += o.latitude_deg.to_radians();
        x[idx::V] += o.speed_mps;
        x[idx::GAMMA] += o.flight_path_deg.to_radians();
        x[idx::PSI] += o.heading_deg.to_radians();
        x
    }

    /// The vehicle flown must be the one the reference was planned for: a campaign gives it
    /// once (its top-level `[vehicle]`), a flight file beside a mission file must agree.
    pub fn check_vehicle(
        &self,
        mission: &crate::trajectory::mission::Mission,
    ) -> Result<(), VehicleMismatch> {
        if self.vehicle == mission.vehicle {
            Ok(())
        } else {
            Err(VehicleMismatch)
        }
    }
}

/// The paper's three closed-loop scenarios (section 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PaperScenario {
    /// Section 4.2: truth = model, small navigation noise, offline J_GPM1 reference.
    Normal,
    /// Section 4.3: C_D +10 %, C_L0 −20 % in the truth, offline reference, guidance on the
    /// nominal coefficients.
    CoefficientError,
    /// Section 4.4: the same errors, the UKF's estimates in the loop, J_GPM2 replanned to
    /// (50° E, 25° N, 30 km) from the state at 120 s and switched to at 130 s; then replanned
    /// again when the estimates of factors unobservable at 120 s (η_D2, η_L2: their terms grow
    /// as the speed falls) have moved (see docs/simulation.md for why one replan cannot be
    /// enough).
    OnlineReplan,
}

impl PaperScenario {
    /// All three, in the paper's order.
    pub const ALL: [PaperScenario; 3] = [
        PaperScenario::Normal,
        PaperScenario::CoefficientError,
        PaperScenario::OnlineReplan,
    ];

    /// Name used on the command line and in file names.
    pub fn name(&self) -> &'static str {
        match self {
            PaperScenario::Normal => "normal",
            PaperScenario::CoefficientError => "coefficient_error",
            PaperScenario::OnlineReplan => "online_replan",
        }
    }

    /// Parse a name.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s || p.name().replace('_', "-") == s)
    }

    /// The paper's coefficient errors: C_D +10 % (all drag factors 1.1), C_L0 −20 %.
    pub fn paper_errors() -> CoeffFactors {
        CoeffFactors::PAPER_ERRORS
    }

    /// The flight configuration.
    pub fn config(&self) -> FlightConfig {
        let mut c = FlightConfig::default();
        match self {
            PaperScenario::Normal => {}
            PaperScenario::CoefficientError => {
                c.truth_eta = Self::paper_errors();
                c.guidance.use_estimates = false;
            }
            PaperScenario::OnlineReplan => {
                c.truth_eta = Self::paper_errors();
                c.replan.scheduled = Some(ScheduledReplan {
                    start_s: 120.0,
                    switch_s: 130.0,
                });
                c.replan.event = Some(EventReplan::default());
            }
        }
        c
    }
}

/// A flight's vehicle differs from its mission's ([`FlightConfig::check_vehicle`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("its vehicle differs from the mission's; give both the same vehicle")]
pub struct VehicleMismatch;

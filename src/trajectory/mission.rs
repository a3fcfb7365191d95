//! A mission file for `reentry plan`: the vehicle, the initial state, the terminal conditions,
//! the problem (J_GPM1 or J_GPM2) and the planner settings. Campaign files will embed the same
//! tables.

use super::glide::{
    ReentryCost, ReentryProblem, TerminalConditions, offline_spec, open_loop_guess,
};
use super::gpm::GpmError;
use super::planner::{Plan, PlannerSettings, plan};
use crate::dynamics::EntryState;
use crate::dynamics::idx;
use crate::input::{ConfigError, Invalid, Validate, parse_toml, require_finite};
use crate::results::Table;
use crate::vehicle::{CoeffFactors, Vehicle};
use reentry_schema::flight::reference as rf;
use serde::{Deserialize, Serialize};

/// The open-loop flight that seeds the planner: constant α and σ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuessSettings {
    /// AOA of the open-loop guess, deg.
    pub alpha_deg: f64,
    /// Bank of the open-loop guess, deg.
    pub bank_deg: f64,
}

impl Default for GuessSettings {
    fn default() -> Self {
        Self {
            alpha_deg: 18.0,
            bank_deg: -40.0,
        }
    }
}

/// A mission: everything `reentry plan` needs. Every table is optional; the defaults are the
/// paper's offline problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mission {
    /// Vehicle overrides.
    pub vehicle: Vehicle,
    /// Coefficient factors the planner assumes.
    pub eta: CoeffFactors,
    /// Initial state.
    pub initial: EntryState,
    /// Terminal conditions.
    pub terminal: TerminalConditions,
    /// The cost of eq. 10.
    pub cost: ReentryCost,
    /// Planner settings.
    pub planner: PlannerSettings,
    /// Open-loop guess.
    pub guess: GuessSettings,
}

impl Default for Mission {
    fn default() -> Self {
        Self {
            vehicle: Vehicle::default(),
            eta: CoeffFactors::NOMINAL,
            initial: EntryState::default(),
            terminal: TerminalConditions::default(),
            cost: ReentryCost::MaxLatitude,
            planner: PlannerSettings::offline(),
            guess: GuessSettings::default(),
        }
    }
}

impl Mission {
    /// Read and validate a mission file; errors name file, line and key.
    pub fn from_toml(file: &str, text: &str) -> Result<Self, ConfigError> {
        let m: Mission = parse_toml(file, text)?;
        m.validate()
            .map_err(|e| ConfigError::from_invalid(file, text, e))?;
        Ok(m)
    }

    /// Plan the mission's reference from its open-loop guess.
    pub fn plan(&self) -> Result<Plan, GpmError> {
        let p = &self.planner;
        let spec = offline_spec(
            &self.vehicle,
            &self.initial,
            &self.terminal,
            (p.final_time_min_s, p.final_time_max_s),
        );
        let final_alt = match self.cost {
            ReentryCost::TargetMiss { altitude_m, .. } => altitude_m,
            ReentryCost::MaxLatitude => self.terminal.altitude_m,
        };
        let mut spec = spec;
        if let ReentryCost::TargetMiss { .. } = self.cost {
            // The target's altitude is in the cost, not a terminal condition.
            spec.terminal[0] = super::problem::Boundary::Free;
        }
        let guess = open_loop_guess(
            &self.vehicle,
            &self.initial,
            &self.eta,
            self.guess.alpha_deg.to_radians(),
            self.guess.bank_deg.to_radians(),
            final_alt,
        );
        let problem = ReentryProblem {
            vehicle: self.vehicle,
            eta: self.eta,
            cost: self.cost,
            moment_weight: p.moment_weight,
        };
        plan(&problem, &spec, &guess, p)
    }
}

impl Validate for Mission {
    /// Check every field.
    fn validate(&self) -> Result<(), Invalid> {
        self.vehicle.validate_at("vehicle")?;
        self.eta.validate_at("eta")?;
        let i = &self.initial;
        for (k, v) in [
            ("altitude_m", i.altitude_m),
            ("longitude_deg", i.longitude_deg),
            ("latitude_deg", i.latitude_deg),
            ("speed_mps", i.speed_mps),
            ("flight_path_deg", i.flight_path_deg),
            ("heading_deg", i.heading_deg),
        ] {
            require_finite(&format!("initial.{k}"), v)?;
        }
        if i.speed_mps <= 0.0 {
            return Err(Invalid::new("initial.speed_mps", "must be > 0"));
        }
        if !self.terminal.altitude_m.is_finite() || i.altitude_m <= self.terminal.altitude_m {
            return Err(Invalid::new(
                "initial.altitude_m",
                "must be above terminal.altitude_m",
            ));
        }
        if i.latitude_deg.abs() >= 85.0 {
            return Err(Invalid::new("initial.latitude_deg", "must lie within ±85°"));
        }
        let t = &self.terminal;
        if !(t.speed_mps > 0.0 && t.speed_mps < i.speed_mps) {
            return Err(Invalid::new(
                "terminal.speed_mps",
                "must be positive and below initial.speed_mps",
            ));
        }
        if !t.flight_path_deg.is_finite() || t.flight_path_deg.abs() >= 45.0 {
            return Err(Invalid::new(
                "terminal.flight_path_deg",
                "must lie within ±45°",
            ));
        }
        self.planner.validate_at("planner")?;
        if let ReentryCost::TargetMiss {
            altitude_m,
            longitude_deg,
            latitude_deg,
        } = self.cost
        {
            crate::input::validate_target(altitude_m, longitude_deg, latitude_deg)
                .map_err(|e| e.within("cost"))?;
        }
        // The open-loop guess flies these; outside the vehicle's box it is no guess.
        let l = &self.vehicle.limits;
        crate::input::require_within(
            "guess.alpha_deg",
            self.guess.alpha_deg,
            l.alpha_min_deg,
            l.alpha_max_deg,
        )?;
        crate::input::require_within(
            "guess.bank_deg",
            self.guess.bank_deg,
            -l.bank_max_deg,
            l.bank_max_deg,
        )?;
        Ok(())
    }
}

/// Why a mission has no reference to fly.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    /// The problem could not be posed or solved.
    #[error(transparent)]
    Planner(#[from] GpmError),
    /// The planner ended without converging: its solution is no reference.
    #[error("the planner did not converge ({status}: {message})")]
    NotConverged {
        /// The planner's status.
        status: &'static str,
        /// Its message.
        message: String,
    },
}

impl Mission {
    /// [`Mission::plan`], and only a converged plan: the reference a flight or a campaign
    /// may fly.
    pub fn reference(&self) -> Result<Plan, ReferenceError> {
        let plan = self.plan()?;
        if plan.reference.status == super::gpm::Status::Converged {
            Ok(plan)
        } else {
            Err(ReferenceError::NotConverged {
                status: plan.reference.status.as_str(),
                message: plan.reference.message.clone(),
            })
        }
    }
}

/// Summary of a plan, as written to `plan.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanSummary {
    /// Solver status of the 12-state stage.
    pub status: String,
    /// Why, when not converged.
    pub message: String,
    /// SCP iterations (3-DOF + 12-state).
    pub iterations: usize,
    /// Iterations of the 3-DOF stage.
    pub iterations_3dof: usize,
    /// Wall time of the whole plan, s.
    pub solve_wall_s: f64,
    /// Collocation nodes.
    pub nodes: usize,
    /// Mesh segments.
    pub segments: usize,
    /// Final time, s.
    pub final_time_s: f64,
    /// Final latitude, deg.
    pub final_lat_deg: f64,
    /// Final longitude, deg.
    pub final_lon_deg: f64,
    /// Final altitude, m.
    pub final_altitude_m: f64,
    /// Final speed, m/s.
    pub final_speed_mps: f64,
    /// Final flight-path angle, deg.
    pub final_gamma_deg: f64,
    /// Maximum heating rate over the nodes, W/m².
    pub max_heat_rate_w_m2: f64,
    /// Maximum dynamic pressure, Pa.
    pub max_dynamic_pressure_pa: f64,
    /// Maximum load factor.
    pub max_load_factor: f64,
    /// Final latitude of the 3-DOF optimum, deg.
    pub final_lat_3dof_deg: f64,
}

/// The reference as a table (time, 12 states, 3 moments, path quantities) at the solution's
/// boundary and collocation points, and its summary.
pub fn reference_table(mission: &Mission, plan: &Plan) -> (Table, PlanSummary) {
    let sol = &plan.reference;
    let v = &mission.vehicle;
    let pts = sol.points();
    let col = |f: &dyn Fn(f64, &[f64; 12]) -> f64| {
        pts.iter().map(|(t, x)| f(*t, x)).collect::<Vec<f64>>()
    };
    let mut t = Table::default();
    let r0 = v.earth.radius_m;
    t.f64(rf::T_S.name, col(&|t, _| t));
    t.f64(rf::R_M.name, col(&|_, x| x[idx::R]));
    t.f64(rf::ALTITUDE_M.name, col(&|_, x| x[idx::R] - r0));
    // The radius and speed in SI, the angles and body rates in degrees.
    for (i, c) in rf::STATES.iter().enumerate().skip(1) {
        let in_degrees = i != 3;
        t.f64(
            c.name,
            col(&|_, x| if in_degrees { x[i].to_degrees() } else { x[i] }),
        );
    }
    for (i, c) in rf::MOMENTS.iter().enumerate() {
        t.f64(c.name, col(&|t, _| sol.control_at(t)[i]));
    }
    let pq: Vec<_> = pts
        .iter()
        .map(|(_, x)| v.path_quantities(x[idx::R], x[idx::V], x[idx::ALPHA], &mission.eta))
        .collect();
    t.f64(
        rf::HEAT_RATE_W_M2.name,
        pq.iter().map(|p| p.heat_rate_w_m2).collect(),
    );
    t.f64(
        rf::DYNAMIC_PRESSURE_PA.name,
        pq.iter().map(|p| p.dynamic_pressure_pa).collect(),
    );
    t.f64(
        rf::LOAD_FACTOR.name,
        pq.iter().map(|p| p.load_factor).collect(),
    );
    let max = |f: &dyn Fn(&crate::vehicle::PathQuantities<f64>) -> f64| {
        pq.iter().map(f).fold(0.0, f64::max)
    };
    let xf = sol.final_state();
    let summary = PlanSummary {
        status: sol.status.as_str().to_string(),
        message: sol.message.clone(),
        iterations: plan.iterations(),
        iterations_3dof: plan.point_mass.as_ref().map_or(0, |p| p.iterations),
        solve_wall_s: plan.wall_s,
        nodes: mission.planner.nodes,
        segments: mission.planner.segments,
        final_time_s: sol.tf_s,
        final_lat_deg: xf[idx::PHI].to_degrees(),
        final_lon_deg: xf[idx::THETA].to_degrees(),
        final_altitude_m: xf[idx::R] - r0,
        final_speed_mps: xf[idx::V],
        final_gamma_deg: xf[idx::GAMMA].to_degrees(),
        max_heat_rate_w_m2: max(&|p| p.heat_rate_w_m2),
        max_dynamic_pressure_pa: max(&|p| p.dynamic_pressure_pa),
        max_load_factor: max(&|p| p.load_factor),
        final_lat_3dof_deg: plan
            .point_mass
            .as_ref()
            .map_or(f64::NAN, |p| p.final_state()[2].to_degrees()),
    };
    (t, summary)
}

//! The online replan as a self-contained problem (paper section 4.4): J_GPM2 from an in-flight
//! 12-state estimate with the estimated coefficient factors, seeded from the active reference.
//! The closed loop builds one of these per replan and solves it; the planner regression set
//! (tests/data) stores them as captured from dispersed flights, so that both solve exactly the
//! same problem.
//!
//! A replan starts wherever the vehicle is. Two things there are outside the planner's control
//! and must not make the problem infeasible by construction: a path quantity (eq. 5) already
//! at or beyond its limit (the path limits are then elastic over the recovery window,
//! [`PlannerSettings::recovery_s`], and the excess the solution keeps is reported as a
//! [`Recovery`]), and a measured flow angle or body rate outside the planning box (which is
//! the vehicle's box less a margin: that bound is widened to take the start in).

use super::glide::{
    ReentryCost, ReentryProblem, TerminalConditions, guess_from_reference, online_spec,
};
use super::gpm::{GpmError, Solution};
use super::planner::{Plan, PlannerSettings, Stages, plan_stages};
use super::problem::{InitialGuess, OptimalControlProblem};
use crate::vehicle::{CoeffFactors, Vehicle};
use serde::{Deserialize, Serialize};

/// Samples of the active reference that seed a replan (times ascending from the start).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplanGuess {
    /// Sample times, s.
    pub times_s: Vec<f64>,
    /// 12-state samples.
    pub states: Vec<[f64; 12]>,
    /// Moment samples, N·m.
    pub controls: Vec<[f64; 3]>,
}

impl ReplanGuess {
    /// `samples` + 1 evenly spaced samples of `reference` from `t0_s` to its end.
    pub fn from_reference(reference: &Solution<12, 3>, t0_s: f64, samples: usize) -> Self {
        let g = guess_from_reference(reference, t0_s, samples);
        Self {
            times_s: g.times_s,
            states: g.states,
            controls: g.controls,
        }
    }

    fn as_initial_guess(&self) -> InitialGuess<12, 3> {
        InitialGuess {
            times_s: self.times_s.clone(),
            states: self.states.clone(),
            controls: self.controls.clone(),
        }
    }
}

/// One online replan: everything the planner is given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplanProblem {
    /// The vehicle as the planner believes it (flow-angle limits already less the replan's
    /// margin; the path-limit margins are planner settings).
    pub vehicle: Vehicle,
    /// Estimated coefficient factors.
    pub eta: CoeffFactors,
    /// Start time, s.
    pub t0_s: f64,
    /// Start state (eq. 9's 12 states, SI, radians).
    pub x0: [f64; 12],
    /// The cost (J_GPM2's target).
    pub cost: ReentryCost,
    /// Terminal speed and flight-path angle.
    pub terminal: TerminalConditions,
    /// Final-time bounds, s (absolute).
    pub final_time_s: [f64; 2],
    /// The seed.
    pub guess: ReplanGuess,
}

/// How a replan's path limits were recovered (all fractions of the planning limits, i.e.
/// with their margins: 0.02 is 2 % over).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Recovery {
    /// Largest excess over the three path limits at the start state (negative: the room left).
    pub start_excess: f64,
    /// Largest excess of the planned path over the collocation points (≤ 0: none).
    pub planned_max_excess: f64,
    /// Time from the start after which the planned path is within every limit, s (0: never
    /// outside).
    pub recovered_after_s: f64,
}

/// A start state outside the planner's state bounds: the start is a fixed boundary condition,
/// so such a replan is infeasible by construction and is not asked (e.g. a flight already
/// slower than the planner's 300 m/s speed floor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutsideDomain {
    /// The point-mass state out of bounds (`altitude`, `speed`, …).
    pub state: &'static str,
    /// Its value, in the unit of `unit`.
    pub value: f64,
    /// The planner's bounds, same unit.
    pub bounds: (f64, f64),
    /// Unit of the three numbers.
    pub unit: &'static str,
}

impl std::fmt::Display for OutsideDomain {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {:.1} {} outside the planner's [{:.1}, {:.1}] {}",
            self.state, self.value, self.unit, self.bounds.0, self.bounds.1, self.unit
        )
    }
}

/// A solved replan.
#[derive(Debug, Clone)]
pub struct Replanned {
    /// Both stages' solutions.
    pub plan: Plan,
    /// The path-limit recovery along the new reference.
    pub recovery: Recovery,
}

impl ReplanProblem {
    /// The first point-mass state of the start outside the planner's bounds, if any. The
    /// flow angles and body rates are not checked: their bounds widen to the start.
    pub fn outside_domain(&self) -> Option<OutsideDomain> {
        let (b, _) = super::glide::reentry_bounds(&self.vehicle);
        let r0 = self.vehicle.earth.radius_m;
        let names = [
            ("altitude", "m"),
            ("longitude", "deg"),
            ("latitude", "deg"),
            ("speed", "m/s"),
            ("flight-path angle", "deg"),
            ("heading", "deg"),
        ];
        (0..6).find_map(|i| {
            let (x, lo, hi) = (self.x0[i], b.lower[i], b.upper[i]);
            // NaN is outside too.
            if x >= lo && x <= hi {
                return None;
            }
            let (state, unit) = names[i];
            let to_unit = |v: f64| match i {
                0 => v - r0,
                3 => v,
                _ => v.to_degrees(),
            };
            Some(OutsideDomain {
                state,
                value: to_unit(x),
                bounds: (to_unit(lo), to_unit(hi)),
                unit,
            })
        })
    }

    /// Solve with `settings` (the online planner's).
    pub fn solve(&self, settings: &PlannerSettings) -> Result<Replanned, GpmError> {
        let mut spec = online_spec(
            &self.vehicle,
            self.t0_s,
            &self.x0,
            &self.terminal,
            (self.final_time_s[0], self.final_time_s[1]),
        );
        // A start outside the planning box (noisy attitude, a margin tighter than the
        // vehicle's own limits) widens that bound just enough to hold it.
        for i in 6..12 {
            let b = &mut spec.state_bounds;
            b.lower[i] = b.lower[i].min(self.x0[i]);
            b.upper[i] = b.upper[i].max(self.x0[i]);
        }
        let problem = ReentryProblem {
            vehicle: self.vehicle,
            eta: self.eta,
            cost: self.cost,
            moment_weight: settings.moment_weight,
        };
        let plan = plan_stages(
            &problem,
            &spec,
            &self.guess.as_initial_guess(),
            settings,
            self.stages(settings),
        )?;
        let recovery = self.recovery(settings, &plan.reference);
        Ok(Replanned { plan, recovery })
    }

    /// Distance of the seed's last sample from the target, m (NaN without a seed or a target).
    pub fn seed_miss_m(&self) -> f64 {
        self.guess
            .states
            .last()
            .map_or(f64::NAN, |x| self.cost.target_miss_m(&self.vehicle, x))
    }

    /// The stages `settings` solve this problem with: the 12-state stage alone when the seed
    /// already reaches the target ([`PlannerSettings::reseed_miss_m`]).
    pub fn stages(&self, settings: &PlannerSettings) -> Stages {
        // NaN compares false: no target, both stages.
        if settings.reseed_miss_m > 0.0 && self.seed_miss_m() <= settings.reseed_miss_m {
            Stages::TwelveStateOnly
        } else {
            Stages::Both
        }
    }

    /// The largest excess of `x` at `t` over the three path limits the replan plans with
    /// (the vehicle's, shrunk by the margins of `settings`), as a fraction of the limit;
    /// negative: the room left.
    pub fn path_excess(&self, settings: &PlannerSettings, x: &[f64; 12], t: f64) -> f64 {
        largest_excess(&self.planning_problem(settings), x, t)
    }

    /// The problem whose path constraints the replan plans with: the vehicle with the path
    /// margins of `settings`, the replan's factors.
    fn planning_problem(&self, settings: &PlannerSettings) -> ReentryProblem {
        ReentryProblem {
            vehicle: settings.with_path_margins(&self.vehicle),
            eta: self.eta,
            cost: self.cost,
            moment_weight: 0.0,
        }
    }

    /// The path-limit excesses at the start and along `reference`.
    fn recovery(&self, settings: &PlannerSettings, reference: &Solution<12, 3>) -> Recovery {
        let problem = self.planning_problem(settings);
        let excess = |x: &[f64; 12], t: f64| largest_excess(&problem, x, t);
        let start_excess = excess(&self.x0, self.t0_s);
        let mut planned_max_excess = f64::NEG_INFINITY;
        let mut recovered_after_s: f64 = 0.0;
        for (t, x) in reference.node_times_s.iter().zip(&reference.node_states) {
            let e = excess(x, *t);
            planned_max_excess = planned_max_excess.max(e);
            if e > 0.0 {
                recovered_after_s = recovered_after_s.max(t - self.t0_s);
            }
        }
        Recovery {
            start_excess,
            planned_max_excess,
            recovered_after_s,
        }
    }
}

/// The largest of `problem`'s path excesses at `x`, `t`, as a fraction of the limit (its
/// constraints are ln(g/g_max) ≤ 0).
fn largest_excess(problem: &ReentryProblem, x: &[f64; 12], t: f64) -> f64 {
    let mut g = [0.0; 3];
    problem.path(x, &[0.0; 3], t, &mut g);
    g.iter().fold(f64::NEG_INFINITY, |a, v| a.max(v.exp_m1()))
}

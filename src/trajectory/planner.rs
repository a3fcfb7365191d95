//! The re-entry planner: its settings (mesh, SCP settings, path margins, validation), the
//! two-stage solve (point-mass optimum, then the 12-state problem from it) and the plan it
//! returns.

use super::glide::{
    ReentryCost, ReentryProblem, TerminalConditions, offline_spec, open_loop_guess,
};
use super::gpm::{Gpm, GpmError, QpSolver, ScpSettings, Solution, Status};
use super::mesh::Mesh;
use super::point_mass_stage::{
    PointMassProblem, guess_from_point_mass, point_mass_guess, point_mass_spec,
};
use super::problem::{InitialGuess, ProblemSpec};
use crate::dynamics::EntryState;
use crate::input::{Invalid, Validate};
use crate::vehicle::{CoeffFactors, Vehicle};
use serde::{Deserialize, Serialize};

/// Most mesh segments a planner may be given (a subproblem's size grows with them).
pub const MAX_SEGMENTS: usize = 200;
/// Most collocation nodes a planner may be given (186 is the paper's offline count; a
/// subproblem of 2000 nodes already takes seconds).
pub const MAX_NODES: usize = 2000;
/// Fewest segments a mesh sized to a short problem keeps ([`PlannerSettings::mesh_horizon_s`]):
/// a replan's first seconds bring the measured attitude onto the plan, and a mesh of fewer
/// segments puts its first points tens of seconds apart even over a 200 s remainder.
pub const MIN_SCALED_SEGMENTS: usize = 4;

/// How the re-entry planner discretizes and solves (defaults measured in docs/trajectory.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerSettings {
    /// Mesh segments.
    pub segments: usize,
    /// Total Legendre–Gauss points over all segments.
    pub nodes: usize,
    /// Weight of the moment regularization (see [`ReentryProblem::moment_weight`]).
    pub moment_weight: f64,
    /// Initial trust-region weight of the 12-state solve (it starts from the 3-DOF optimum,
    /// which is close).
    pub trust_weight_12: f64,
    /// Ratio above which the trust region widens, 3-DOF stage ([`ScpSettings::expand_ratio`]:
    /// the 3-DOF solves converge in fewer iterations at 0.5, the 12-state ones at 0.75).
    pub expand_ratio_3dof: f64,
    /// The same for the 12-state stage.
    pub expand_ratio_12: f64,
    /// SCP iteration limit of each stage.
    pub max_iterations: usize,
    /// Legendre–Gauss points of the 3-DOF stage's mesh (same segments); 0: as many as the
    /// 12-state stage.
    pub nodes_3dof: usize,
    /// Accepted iterations over which the stall test watches the cost ([`ScpSettings::stall_window`]).
    pub stall_window: usize,
    /// Stop on the objective proper, the moment regularization aside, in the 12-state stage
    /// ([`ScpSettings::regularization_residuals`]).
    pub regularization_stop: bool,
    /// Converged once the merit improves by less than this (relative) over `stall_window`
    /// accepted iterations; the tail beyond it only polishes the moment regularization.
    pub cost_tolerance: f64,
    /// Largest scaled collocation defect of a converged solution (1e-5 of a state's range:
    /// 0.4 m of altitude, 0.04 m/s, 2e-4° of α).
    pub defect_tolerance: f64,
    /// Second-order corrections: off here, where per-row penalties already keep steps long and
    /// the extra QP solves cost more time than the iterations they save (measured: online
    /// 8.4 s with, 6.3 s without; offline 10.1 s and 9.2 s).
    pub second_order_correction: bool,
    /// Final-time bounds, s from the start of the problem.
    pub final_time_min_s: f64,
    /// Upper final-time bound, s.
    pub final_time_max_s: f64,
    /// Margin kept inside the heating-rate limit, as a fraction of it (0.05: plan to 95 % of
    /// Q_max); 3 % by default (0 in the paper's problem, [`paper_offline`]). A reference that
    /// rides a limit leaves the tracking loop no room: a flight slightly below it is over the
    /// limit, and the path guard (`guidance::path_guard`), whose floor is the limit itself,
    /// would act on the reference's own path (docs/guidance.md).
    pub heat_rate_margin: f64,
    /// Margin inside the dynamic-pressure limit, fraction of it.
    pub dynamic_pressure_margin: f64,
    /// Margin inside the load-factor limit, fraction of it.
    pub load_factor_margin: f64,
    /// Recovery window of the path limits, s ([`ProblemSpec::path_recovery_s`]): an online
    /// replan may start at or beyond a limit (the flight computer cannot undo the present), so
    /// the limits are elastic for this long after its start and hard after it.
    pub recovery_s: f64,
    /// Penalty weight of the excess within the recovery window
    /// ([`ScpSettings::recovery_weight`]).
    pub recovery_weight: f64,
    /// Length of a first mesh segment of its own at the start, s (0: none): a replan starts
    /// from a measured attitude and body rates that the first seconds must bring onto the
    /// plan, a transient that the first point of a 110 s segment (4 s after the start) skips.
    pub start_segment_s: f64,
    /// Gauss points of that first segment (on top of `nodes`).
    pub start_segment_nodes: usize,
    /// Hessian of the Lagrangian in the subproblems ([`ScpSettings::exact_hessian`]).
    pub exact_hessian: bool,
    /// Gap and feasibility tolerance of each convex subproblem ([`ScpSettings::qp_tolerance`]).
    pub qp_tolerance: f64,
    /// Residual at which each KKT solve stops its iterative refinement
    /// ([`ScpSettings::qp_refinement_tolerance`]).
    pub qp_refinement_tolerance: f64,
    /// The subproblems' solver ([`ScpSettings::qp_solver`]).
    pub qp_solver: QpSolver,
    /// A replan whose seed already ends within this distance of the target, m (a previous
    /// replan's reference: an event replan) skips the 3-DOF stage and seeds the 12-state stage
    /// from it ([`Stages::TwelveStateOnly`]); 0: always both stages.
    pub reseed_miss_m: f64,
    /// SCP iteration limit of a 12-state stage seeded that way, capped by `max_iterations`
    /// (as many online: no cap). From such a seed the stage converges in 2–5 iterations, and
    /// one that has not within 8 is mostly a target out of reach, which the 3-DOF stage tells
    /// faster (the flight then solves both stages, `simulation::replanning`); but a cap of 8
    /// lost 6 flights of the 1000-run campaign and rescued none (docs/trajectory.md).
    pub reseed_max_iterations: usize,
    /// Length of problem the mesh is laid out for, s; a shorter problem (a late replan) gets
    /// proportionally fewer segments and nodes, the same points per second
    /// ([`PlannerSettings::segments_for`]); 0: the same mesh for every length. Each
    /// subproblem's factorization grows with the segments at fixed points per segment.
    pub mesh_horizon_s: f64,
    /// Length of the terminal window of the mesh, s (0: none): its last `end_window_s` get
    /// `end_window_segments` segments of their own, and a problem shorter than two windows
    /// is meshed at that density throughout. The terminal conditions are met by a fast final
    /// manoeuvre (a dive and pull-up of 100–120 s that bleeds the last speed), which a mesh
    /// sized to the horizon would cover with one 110 s polynomial: the flight then tracks a
    /// reference its dynamics do not follow and ends 1.3–1.5 m/s off (docs/trajectory.md).
    pub end_window_s: f64,
    /// Segments of the terminal window, each with the mesh's mean points per segment.
    pub end_window_segments: usize,
    /// Wall-time budget of a whole plan (both stages), s; ∞: none. A finite budget makes the
    /// result depend on the machine when it binds.
    pub time_limit_s: f64,
    /// Accepted iterations after which an infeasible solve whose merit is flat stops as
    /// `stalled` ([`ScpSettings::stall_after`]); 0: never.
    pub stall_after: usize,
    /// Escalations of the exact-penalty weights before a stage ends `stalled`
    /// ([`ScpSettings::penalty_escalations`]); 0: none.
    pub penalty_escalations: usize,
    /// Factor of each escalation ([`ScpSettings::penalty_escalation_factor`]).
    pub penalty_escalation_factor: f64,
    /// Cap of the dynamics rows' exact-penalty weights
    /// ([`ScpSettings::virtual_control_cap`]), at least the weight each row starts at
    /// ([`ScpSettings::virtual_control_weight`], 1e2): the default leaves them there.
    pub virtual_control_cap: f64,
    /// A plan whose miss moved by less than this over the last accepted iteration is
    /// converged once feasible, m (0: off; [`ScpSettings::residual_tolerance`]).
    pub miss_tolerance_m: f64,
    /// Most SCP iterations of the whole plan, both stages together (None: each stage has its
    /// own `max_iterations`). A plan that reaches it ends `iteration_limit`. Set by a
    /// flight's replan for each of its solves from what is left of its own budget
    /// (`[flight.replan] max_iterations`), not read from a planner table.
    #[serde(skip)]
    pub iteration_budget: Option<usize>,
}

impl PlannerSettings {
    /// The offline problem: 20 segments, 186 nodes (the paper's count).
    pub fn offline() -> Self {
        Self {
            segments: 20,
            nodes: 186,
            moment_weight: 1e-3,
            trust_weight_12: 1e-3,
            expand_ratio_3dof: 0.5,
            expand_ratio_12: 0.75,
            max_iterations: 100,
            regularization_stop: true,
            stall_window: 3,
            nodes_3dof: 0,
            cost_tolerance: 1e-5,
            defect_tolerance: 1e-5,
            second_order_correction: false,
            final_time_min_s: 1000.0,
            final_time_max_s: 4000.0,
            heat_rate_margin: 0.03,
            dynamic_pressure_margin: 0.0,
            load_factor_margin: 0.0,
            recovery_s: 0.0,
            recovery_weight: 1e-3,
            start_segment_s: 0.0,
            start_segment_nodes: 4,
            qp_tolerance: 1e-8,
            qp_refinement_tolerance: 1e-10,
            qp_solver: QpSolver::Clarabel,
            reseed_miss_m: 0.0,
            reseed_max_iterations: 100,
            mesh_horizon_s: 0.0,
            end_window_s: 0.0,
            end_window_segments: 5,
            exact_hessian: true,
            time_limit_s: f64::INFINITY,
            stall_after: 0,
            penalty_escalations: 0,
            penalty_escalation_factor: 1e2,
            virtual_control_cap: ScpSettings::default().virtual_control_weight,
            miss_tolerance_m: 0.0,
            iteration_budget: None,
        }
    }

    /// The online problem: 89 nodes (the paper's count) on 15 segments, the 3-DOF stage on 45.
    /// J_GPM2 is flat once the target is reached (every trajectory through it is optimal) and
    /// the moment regularization only picks one of them, so the 12-state stage starts with a
    /// wide trust region (weight 1, which keeps it near the 3-DOF optimum) and stops when it
    /// is feasible and the miss has not moved over one accepted iteration (2: 0.66 s median
    /// over 137 dispersed replans, 1: 0.44 s, every one converged, largest miss 3.3 m).
    /// Shorter segments make each subproblem cheaper (its factorization grows with the cube of
    /// the points per segment). A replan may start beyond a path limit: the limits are elastic
    /// for its first 60 s (the dispersed replans recover within 20–42 s). It gives up after
    /// 40 SCP iterations a stage or after 16 accepted infeasible ones with a flat merit
    /// (`stalled`), whichever comes first. No wall-time budget: a budget in seconds would make
    /// a flight's outcome depend on the machine and its load, and a replay differ from the
    /// campaign; the flight charges a replan its iterations instead (`[flight.replan]
    /// iteration_s`).
    /// Measured in docs/trajectory.md.
    pub fn online() -> Self {
        Self {
            segments: 15,
            nodes: 89,
            nodes_3dof: 45,
            trust_weight_12: 1.0,
            stall_window: 1,
            max_iterations: 40,
            recovery_s: 60.0,
            stall_after: 16,
            reseed_miss_m: 1000.0,
            reseed_max_iterations: 40,
            ..Self::offline()
        }
    }

    /// The meshes of the 12-state and the 3-DOF stage for a problem expected to last
    /// `duration_s`: uniform, sized to it ([`PlannerSettings::mesh_horizon_s`]), ahead of the
    /// terminal window when there is one and behind the start segment when there is one.
    pub fn meshes(&self, duration_s: f64) -> (Mesh, Mesh) {
        let n3 = if self.nodes_3dof > 0 {
            self.nodes_3dof
        } else {
            self.nodes
        };
        let (segments, end_fraction) = self.layout(duration_s);
        let scaled = |n: usize| (n * segments).div_ceil(self.segments).max(segments);
        let (mut m12, mut m3) = (
            Mesh::uniform_total(segments, scaled(self.nodes)),
            Mesh::uniform_total(segments, scaled(n3)),
        );
        if end_fraction > 0.0 {
            let each = |n: usize| n.div_ceil(self.segments);
            let k = self.end_window_segments;
            m12 = m12.with_end_segments(end_fraction, k, each(self.nodes));
            m3 = m3.with_end_segments(end_fraction, k, each(n3));
        }
        let f = self.start_segment_s / duration_s;
        let first_segment = m12.breaks[1];
        if self.start_segment_s > 0.0 && f > 0.0 && f < 0.5 * first_segment {
            (
                m12.with_start_segment(f, self.start_segment_nodes),
                m3.with_start_segment(f, self.start_segment_nodes),
            )
        } else {
            (m12, m3)
        }
    }

    /// Segments of the uniform part of the mesh of a problem expected to last `duration_s`,
    /// and the share of the problem in the terminal window behind it (0: none). A window
    /// never makes a mesh of more than `segments` (a problem that long keeps its sized mesh:
    /// a later replan plans its end again); a problem shorter than two
    /// windows has no window but at least the window's density.
    fn layout(&self, duration_s: f64) -> (usize, f64) {
        let w = self.end_window_s;
        if w <= 0.0 || duration_s.is_nan() || duration_s <= 0.0 {
            return (self.segments_for(duration_s), 0.0);
        }
        if duration_s >= 2.0 * w {
            let ahead = self.segments_for(duration_s - w);
            return if ahead + self.end_window_segments <= self.segments {
                (ahead, w / duration_s)
            } else {
                (self.segments_for(duration_s), 0.0)
            };
        }
        let dense = (self.end_window_segments as f64 * duration_s / w).ceil() as usize;
        (
            self.segments_for(duration_s).max(dense).min(self.segments),
            0.0,
        )
    }

    /// Segments of the mesh of a problem expected to last `duration_s`: `segments`, or with a
    /// `mesh_horizon_s` the share of them that keeps the points per second of a problem of
    /// that length (rounded up, at least [`MIN_SCALED_SEGMENTS`], never more than `segments`).
    pub fn segments_for(&self, duration_s: f64) -> usize {
        if self.mesh_horizon_s <= 0.0 || duration_s.is_nan() || duration_s <= 0.0 {
            return self.segments;
        }
        let share = (duration_s / self.mesh_horizon_s).min(1.0);
        ((self.segments as f64 * share).ceil() as usize)
            .max(MIN_SCALED_SEGMENTS)
            .min(self.segments)
    }

    /// `vehicle` with its heating, dynamic-pressure and load-factor limits reduced by the
    /// margins: the vehicle as the planner poses its path constraints.
    pub fn with_path_margins(&self, vehicle: &Vehicle) -> Vehicle {
        let mut v = *vehicle;
        let l = &mut v.limits;
        l.heat_rate_max_w_m2 *= 1.0 - self.heat_rate_margin;
        l.dynamic_pressure_max_pa *= 1.0 - self.dynamic_pressure_margin;
        l.load_factor_max *= 1.0 - self.load_factor_margin;
        v
    }
}

impl Validate for PlannerSettings {
    /// Check every field: finite, in range, bounded sizes.
    fn validate(&self) -> Result<(), Invalid> {
        self.validate_counts()?;
        self.validate_ranges()
    }
}

impl PlannerSettings {
    /// The mesh's sizes and the iteration counts.
    fn validate_counts(&self) -> Result<(), Invalid> {
        let bad = |k: &str, why: &str| Err(Invalid::new(k, why));
        if self.segments == 0 || self.segments > MAX_SEGMENTS {
            return bad("segments", &format!("must lie within 1…{MAX_SEGMENTS}"));
        }
        if self.nodes < self.segments || self.nodes > MAX_NODES {
            return bad(
                "nodes",
                &format!("needs at least one node per segment and at most {MAX_NODES} in all"),
            );
        }
        if self.nodes_3dof != 0 && (self.nodes_3dof < self.segments || self.nodes_3dof > MAX_NODES)
        {
            return bad(
                "nodes_3dof",
                &format!("0, or at least one node per segment and at most {MAX_NODES}"),
            );
        }
        if self.start_segment_nodes == 0 || self.start_segment_nodes > 50 {
            return bad("start_segment_nodes", "must lie within 1…50");
        }
        if self.end_window_segments == 0 || self.end_window_segments > 50 {
            return bad("end_window_segments", "must lie within 1…50");
        }
        if self.max_iterations == 0 || self.max_iterations > 1000 {
            return bad("max_iterations", "must lie within 1…1000");
        }
        if self.reseed_max_iterations == 0 || self.reseed_max_iterations > 1000 {
            return bad("reseed_max_iterations", "must lie within 1…1000");
        }
        if self.iteration_budget == Some(0) {
            return bad("iteration_budget", "must be at least 1");
        }
        if self.stall_window == 0 || self.stall_window > 100 {
            return bad("stall_window", "must lie within 1…100");
        }
        if self.stall_after == 1 || self.stall_after > 1000 {
            return bad("stall_after", "must be 0 (never) or lie within 2…1000");
        }
        if self.penalty_escalations > 10 {
            return bad("penalty_escalations", "must lie within 0…10");
        }
        Ok(())
    }

    /// The weights, margins, tolerances, the time budget and the final-time box.
    fn validate_ranges(&self) -> Result<(), Invalid> {
        let bad = |k: &str, why: &str| Err(Invalid::new(k, why));
        for (k, v, lo, hi) in [
            ("moment_weight", self.moment_weight, 0.0, 1e3),
            ("trust_weight_12", self.trust_weight_12, 1e-9, 1e6),
            ("expand_ratio_3dof", self.expand_ratio_3dof, 0.25, 1.0),
            ("expand_ratio_12", self.expand_ratio_12, 0.25, 1.0),
            ("cost_tolerance", self.cost_tolerance, 1e-12, 1.0),
            ("defect_tolerance", self.defect_tolerance, 1e-12, 1.0),
            ("heat_rate_margin", self.heat_rate_margin, 0.0, 0.5),
            (
                "dynamic_pressure_margin",
                self.dynamic_pressure_margin,
                0.0,
                0.5,
            ),
            ("load_factor_margin", self.load_factor_margin, 0.0, 0.5),
            ("recovery_s", self.recovery_s, 0.0, 600.0),
            ("recovery_weight", self.recovery_weight, 1e-6, 1e2),
            ("start_segment_s", self.start_segment_s, 0.0, 600.0),
            ("reseed_miss_m", self.reseed_miss_m, 0.0, 1e6),
            ("mesh_horizon_s", self.mesh_horizon_s, 0.0, 20_000.0),
            ("end_window_s", self.end_window_s, 0.0, 2_000.0),
            (
                "penalty_escalation_factor",
                self.penalty_escalation_factor,
                1.0,
                1e6,
            ),
            (
                "virtual_control_cap",
                self.virtual_control_cap,
                ScpSettings::default().virtual_control_weight,
                1e8,
            ),
            ("miss_tolerance_m", self.miss_tolerance_m, 0.0, 1e4),
            ("qp_tolerance", self.qp_tolerance, 1e-12, 1e-3),
            (
                "qp_refinement_tolerance",
                self.qp_refinement_tolerance,
                1e-15,
                1e-6,
            ),
        ] {
            if !(v >= lo && v <= hi) {
                return bad(k, &format!("must lie within {lo}…{hi}"));
            }
        }
        if self.time_limit_s.is_nan() || self.time_limit_s <= 0.0 {
            return bad("time_limit_s", "must be > 0 (inf: no budget)");
        }
        if !(self.final_time_min_s > 0.0
            && self.final_time_max_s > self.final_time_min_s
            && self.final_time_max_s <= 20_000.0)
        {
            return bad(
                "final_time_min_s",
                "need 0 < final_time_min_s < final_time_max_s ≤ 20000",
            );
        }
        Ok(())
    }
}

impl Default for PlannerSettings {
    fn default() -> Self {
        Self::offline()
    }
}

/// A planned reference: the 12-state solution and the 3-DOF optimum it started from.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The 3-DOF optimum (α, σ as controls); `None` when the 12-state stage was seeded from
    /// the guess directly ([`Stages::TwelveStateOnly`]).
    pub point_mass: Option<Solution<6, 2>>,
    /// The 12-state reference with moments as controls.
    pub reference: Solution<12, 3>,
    /// Total wall time of both stages, s.
    pub wall_s: f64,
}

impl Plan {
    /// SCP iterations of both stages.
    pub fn iterations(&self) -> usize {
        self.point_mass.as_ref().map_or(0, |p| p.iterations) + self.reference.iterations
    }
}

/// Which stages a plan runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stages {
    /// The 3-DOF problem from the guess's point-mass states, α and σ, then the 12-state
    /// problem from the 3-DOF optimum: for a guess that is not a solution of this problem
    /// (an open-loop flight, a reference to another target).
    Both,
    /// The 12-state problem from the guess itself: for a guess that is already a 12-state
    /// solution to the same target (a previous replan's reference), which the 3-DOF optimum
    /// would only replace by a worse seed.
    TwelveStateOnly,
}

/// Solve a re-entry problem in two stages: the 3-DOF problem from `guess` (its α, σ and
/// point-mass states are used), then the 12-state problem from the 3-DOF optimum.
pub fn plan(
    problem: &ReentryProblem,
    spec: &ProblemSpec<12, 3>,
    guess: &InitialGuess<12, 3>,
    settings: &PlannerSettings,
) -> Result<Plan, GpmError> {
    plan_stages(problem, spec, guess, settings, Stages::Both)
}

/// [`plan`] with a choice of [`Stages`].
pub fn plan_stages(
    problem: &ReentryProblem,
    spec: &ProblemSpec<12, 3>,
    guess: &InitialGuess<12, 3>,
    settings: &PlannerSettings,
    stages: Stages,
) -> Result<Plan, GpmError> {
    let start = std::time::Instant::now();
    let (mesh, mesh3) = settings.meshes(guess.final_time_s() - spec.t0_s);
    let mut problem = problem.clone();
    problem.vehicle = settings.with_path_margins(&problem.vehicle);
    let mut spec = spec.clone();
    spec.path_recovery_s = spec.path_recovery_s.max(settings.recovery_s);
    let budget = settings.iteration_budget.unwrap_or(usize::MAX);
    let scp = ScpSettings {
        max_iterations: settings.max_iterations.min(budget),
        cost_tolerance: settings.cost_tolerance,
        defect_tolerance: settings.defect_tolerance,
        second_order_correction: settings.second_order_correction,
        expand_ratio: settings.expand_ratio_3dof,
        stall_window: settings.stall_window,
        stall_after: settings.stall_after,
        penalty_escalations: settings.penalty_escalations,
        penalty_escalation_factor: settings.penalty_escalation_factor,
        virtual_control_cap: settings.virtual_control_cap,
        residual_tolerance: settings.miss_tolerance_m * super::glide::RESIDUAL_PER_MISS_M,
        time_limit_s: settings.time_limit_s,
        recovery_weight: settings.recovery_weight,
        qp_tolerance: settings.qp_tolerance,
        qp_refinement_tolerance: settings.qp_refinement_tolerance,
        qp_solver: settings.qp_solver,
        exact_hessian: settings.exact_hessian,
        ..ScpSettings::default()
    };
    let (point_mass, guess12) = match stages {
        Stages::Both => {
            let (pm, guess12) = point_mass_stage(&problem, &spec, &mesh3, scp, guess)?;
            (Some(pm), guess12)
        }
        Stages::TwelveStateOnly => (None, guess.clone()),
    };
    let max_iterations = match stages {
        Stages::Both => settings.max_iterations,
        Stages::TwelveStateOnly => settings.max_iterations.min(settings.reseed_max_iterations),
    };
    let left = budget.saturating_sub(point_mass.as_ref().map_or(0, |p| p.iterations));
    problem.moment_weight = settings.moment_weight;
    // The 3-DOF problem is a relaxation of the 12-state one (no rate or moment limits): when
    // it stalls the target is out of reach for both, and the 12-state stage would only stall
    // too, a few seconds later (28 of 28 captured stalled replans, docs/trajectory.md).
    if let Some((status, message)) = point_mass.as_ref().and_then(|pm| ended(pm, left, budget)) {
        let reference = Gpm::new(&problem, &spec, &mesh, scp, &guess12)?
            .unsolved(&problem, &spec, &guess12, status, message)?;
        return Ok(Plan {
            point_mass,
            reference,
            wall_s: start.elapsed().as_secs_f64(),
        });
    }
    // The 12-state stage gets what is left of the budget (at least a little, so that it
    // reports its own status rather than none).
    let left_s = (settings.time_limit_s - start.elapsed().as_secs_f64()).max(1e-3);
    let reference = Gpm::new(
        &problem,
        &spec,
        &mesh,
        ScpSettings {
            trust_weight: settings.trust_weight_12,
            expand_ratio: settings.expand_ratio_12,
            regularization_residuals: settings.regularization_stop,
            time_limit_s: left_s,
            max_iterations: max_iterations.min(left),
            ..scp
        },
        &guess12,
    )?
    .solve(&problem, &spec, &guess12)?;
    Ok(Plan {
        point_mass,
        reference,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// The 3-DOF stage from `guess` (its α, σ and point-mass states) and the 12-state seed from
/// its optimum.
fn point_mass_stage(
    problem: &ReentryProblem,
    spec: &ProblemSpec<12, 3>,
    mesh3: &Mesh,
    scp: ScpSettings,
    guess: &InitialGuess<12, 3>,
) -> Result<(Solution<6, 2>, InitialGuess<12, 3>), GpmError> {
    let pm = PointMassProblem {
        vehicle: problem.vehicle,
        eta: problem.eta,
        cost: problem.cost,
    };
    let spec3 = point_mass_spec(spec);
    let guess3 = point_mass_guess(guess);
    let point_mass = Gpm::new(&pm, &spec3, mesh3, scp, &guess3)?.solve(&pm, &spec3, &guess3)?;
    let guess12 = guess_from_point_mass(&problem.vehicle, &problem.eta, &point_mass, 600);
    Ok((point_mass, guess12))
}

/// How a plan ends after its 3-DOF stage `pm`, if it does: stalled with it, or with no
/// iterations `left` of its `budget`.
fn ended(pm: &Solution<6, 2>, left: usize, budget: usize) -> Option<(Status, String)> {
    if pm.status == Status::Stalled {
        Some((
            Status::Stalled,
            format!("the 3-DOF stage stalled: {}", pm.message),
        ))
    } else if left == 0 {
        let message =
            format!("the plan's budget of {budget} SCP iterations was spent in the 3-DOF stage");
        Some((Status::IterationLimit, message))
    } else {
        None
    }
}

/// The paper's offline problem as the tests and benches pose it: J_GPM1 from the paper's
/// initial state with the nominal vehicle, its specification, the open-loop guess (α = 18°,
/// σ = −40°) and the offline planner settings.
pub fn paper_offline() -> (
    ReentryProblem,
    ProblemSpec<12, 3>,
    InitialGuess<12, 3>,
    PlannerSettings,
) {
    let vehicle = Vehicle::default();
    let eta = CoeffFactors::NOMINAL;
    let initial = EntryState::default();
    // The paper's problem: the heating limit itself, no margin.
    let settings = PlannerSettings {
        heat_rate_margin: 0.0,
        ..PlannerSettings::offline()
    };
    let spec = offline_spec(
        &vehicle,
        &initial,
        &TerminalConditions::default(),
        (settings.final_time_min_s, settings.final_time_max_s),
    );
    let guess = open_loop_guess(
        &vehicle,
        &initial,
        &eta,
        18f64.to_radians(),
        -40f64.to_radians(),
        24_000.0,
    );
    let problem = ReentryProblem {
        vehicle,
        eta,
        cost: ReentryCost::MaxLatitude,
        moment_weight: settings.moment_weight,
    };
    (problem, spec, guess, settings)
}

#[cfg(test)]
mod tests;

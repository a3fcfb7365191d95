//! The SCP method's settings: tolerances, weights and every heuristic of the iteration, each
//! named, documented and range-checked.

use crate::input::{Invalid, Validate, require_nonnegative, require_positive, require_within};

/// Which interior-point solver solves the convex subproblems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpSolver {
    /// Clarabel, its KKT matrix ordered by AMD.
    #[default]
    Clarabel,
    /// The planner's own interior-point method (`trajectory::ipm`), its KKT matrix ordered by
    /// mesh segment: each segment's interior, then the segment boundaries (docs/trajectory.md,
    /// "An elimination order by segment").
    SegmentOrdered,
}

/// Settings of the sequential convex solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScpSettings {
    /// The subproblems' solver.
    pub qp_solver: QpSolver,
    /// Maximum SCP iterations.
    pub max_iterations: usize,
    /// Weight of the quadratic trust-region penalty w_tr (scaled variables).
    pub trust_weight: f64,
    /// Weight of the ℓ1 virtual-control penalty w_vc.
    pub virtual_control_weight: f64,
    /// Smallest per-row penalty: each collocation row's penalty follows twice its multiplier
    /// between this and `virtual_control_cap`.
    pub min_virtual_control_weight: f64,
    /// Largest weight a collocation row's penalty may follow its multiplier up to (at least
    /// `virtual_control_weight`, the weight every row starts at). The ℓ1 penalty is exact
    /// only above the optimal multipliers, and a target out of reach has large ones: the
    /// miss's gradient times the sensitivity of the end point to a defect. Under a cap of
    /// 1e2 the re-entry replans whose target is out of reach settle 36–70 m from it with
    /// defects of 1e-4–1e-2 (the cap buys about 0.5 m of miss per unit of weight), wherever
    /// the nearest reachable plan lies (docs/trajectory.md).
    pub virtual_control_cap: f64,
    /// Weight of the ℓ1 path-constraint slack penalty.
    pub slack_weight: f64,
    /// Weight of the ℓ1 penalty on path-constraint violations within the recovery window
    /// ([`ProblemSpec::path_recovery_s`](super::ProblemSpec::path_recovery_s)): there the violation is part of the objective, not a
    /// constraint. It must stay well below the smallest exact-penalty weight of the dynamics
    /// rows (`min_virtual_control_weight`): otherwise the merit is cheaper to lower by a
    /// dynamics defect in the first seconds than by the excess, the iterates settle on
    /// defects of ~1e-3 and the solve runs into its iteration limit. Measured on 40 dispersed
    /// first replans (docs/trajectory.md): weight 1 → 16 converge, 1e-2 → 39, 1e-3 → 40.
    pub recovery_weight: f64,
    /// Converged when the largest scaled step is below this ...
    pub step_tolerance: f64,
    /// ... the largest scaled dynamics defect below this ...
    pub defect_tolerance: f64,
    /// ... and the largest path-constraint violation below this (units of the constraint).
    pub path_tolerance: f64,
    /// Also converged, when feasible, once the merit improved by less than this (relative to
    /// 1 + |J|) over the last `stall_window` accepted iterations: sequential convex methods
    /// approach the optimum linearly, and the last digits of J are not worth their iterations.
    pub cost_tolerance: f64,
    /// Also converged, when feasible, once √(2·watched merit) moved by less than this over
    /// the last `stall_window` accepted iterations (0: off). For a least-squares cost that is
    /// the residual norm, in the residuals' own units: the relative test asks a residual of
    /// norm ρ to move by less than `cost_tolerance`·(1 + ρ²/2)/ρ, a few centimetres of miss
    /// for a plan whose aim lies a kilometre out of reach, which it approaches by about that
    /// much an iteration.
    pub residual_tolerance: f64,
    /// Accepted iterations over which `cost_tolerance` is measured.
    pub stall_window: usize,
    /// Treat the Lagrange residuals as a regularization that selects among optimal solutions:
    /// the stall test then watches the rest of the cost (Mayer terms and the Lagrange
    /// integrand), so a solve whose objective proper is flat does not iterate on for the
    /// regularization's last digits.
    pub regularization_residuals: bool,
    /// Iteration limit of each Clarabel solve.
    pub qp_max_iterations: u32,
    /// Clarabel's gap and feasibility tolerances (its default is 1e-8).
    pub qp_tolerance: f64,
    /// Residual (relative and absolute) at which Clarabel stops refining each KKT solve.
    /// Its defaults (1e-13, 1e-12) ask for about one refinement step more than an
    /// interior-point method stopping at `qp_tolerance` = 1e-8 needs (docs/trajectory.md).
    pub qp_refinement_tolerance: f64,
    /// Smallest trust-region weight the adaptation goes down to.
    pub min_trust_weight: f64,
    /// The trust region widens (its weight times `expand_factor`) after a step whose ratio of
    /// actual to predicted merit reduction exceeds this; between `shrink_ratio` and this it
    /// stays. 0.75 is the
    /// textbook value (Nocedal & Wright, Alg. 4.1); at 0.5 the 12-state re-entry solves
    /// alternate accepted and rejected steps (measured in docs/trajectory.md).
    pub expand_ratio: f64,
    /// Try a second-order correction when a step's ratio is below `soc_ratio` (one more QP
    /// solve).
    pub second_order_correction: bool,
    /// Add the Hessian of the Lagrangian (projected on the PSD cone, node by node) to the
    /// subproblem, with the multipliers of the previous subproblem: a regularized SQP. Off,
    /// the method is first-order SCP with Gauss–Newton costs.
    pub exact_hessian: bool,
    /// Wall-time budget of the solve, s (∞: none); checked before each subproblem, so a solve
    /// overruns it by at most one iteration. A solve that runs out ends with
    /// [`Status::TimeLimit`](super::Status::TimeLimit). With a finite budget the result can depend on the machine.
    pub time_limit_s: f64,
    /// A solve whose iterate is still infeasible after this many accepted iterations (≥ 2) and
    /// whose merit improved by less than `stall_improvement` (relative) over the last half of
    /// them ends with [`Status::Stalled`](super::Status::Stalled): it is not converging, and every further iteration
    /// only costs time. 0: never.
    pub stall_after: usize,
    /// Relative merit improvement below which an infeasible solve counts as stalled.
    pub stall_improvement: f64,
    /// A step is accepted when its ratio of actual to predicted merit reduction is at least
    /// this (the first step always is).
    pub accept_ratio: f64,
    /// A step whose predicted merit reduction is below this (relative to 1 + |merit|) is
    /// accepted whatever its ratio: there is nothing left to gain, and the ratio of two
    /// rounding-level numbers means nothing.
    pub negligible_prediction: f64,
    /// A second-order correction is tried on a step whose ratio is below this.
    pub soc_ratio: f64,
    /// Below this ratio an accepted step narrows the trust region (its weight grows by
    /// `shrink_factor`); between it and `expand_ratio` the weight stays.
    pub shrink_ratio: f64,
    /// Factor on the trust weight after a step above `expand_ratio` (< 1: a wider region).
    pub expand_factor: f64,
    /// Factor on the trust weight after an accepted step below `shrink_ratio` (> 1).
    pub shrink_factor: f64,
    /// Factor on the trust weight after a rejected step (> 1).
    pub reject_factor: f64,
    /// Above this trust weight no step improves the merit: the solve ends with
    /// [`Status::NumericalFailure`](super::Status::NumericalFailure).
    pub max_trust_weight: f64,
    /// Small steps or vanishing predictions mean stationarity only while the trust weight is
    /// at most this multiple of `trust_weight` (otherwise the region, not the problem, holds
    /// the step back).
    pub loose_trust_factor: f64,
    /// A predicted merit reduction below this (relative to 1 + |merit|) counts as a
    /// stationary point (with the trust region loose).
    pub stationary_prediction: f64,
    /// Each collocation row's exact-penalty weight follows this multiple of its multiplier
    /// (> 1, so the merit keeps its minimum at the solution) ...
    pub penalty_multiplier_factor: f64,
    /// ... and falls by at most this factor per accepted step (early multipliers are rough,
    /// and a penalty that collapses lets the iterates wander).
    pub penalty_decrease_limit: f64,
    /// How many times a stalled solve raises its exact-penalty weights before it ends
    /// `stalled` (0: never). A solve can stall at an infeasible stationary point of the ℓ1
    /// merit: weights that follow the multipliers down make a dynamics defect cheaper than
    /// the objective's last improvement (a replan whose target is out of reach buys its last
    /// 55 m of miss with a defect of ~1e-2). Raising every row's weight, floor and cap by
    /// `penalty_escalation_factor` makes the defect dearer than any objective gain, and the
    /// iterates go on to the feasible plan nearest the target (docs/trajectory.md).
    pub penalty_escalations: usize,
    /// Factor on the exact-penalty weights (each row's, the floor and the cap) at each
    /// escalation (> 1).
    pub penalty_escalation_factor: f64,
}

impl ScpSettings {
    /// The iteration counts and the stall window.
    fn counts_in_range(&self) -> Result<(), Invalid> {
        if self.max_iterations == 0 || self.max_iterations > 100_000 {
            return Err(Invalid::new(
                "max_iterations",
                format!("must lie within 1…100000, got {}", self.max_iterations),
            ));
        }
        if self.qp_max_iterations == 0 {
            return Err(Invalid::new("qp_max_iterations", "must be at least 1"));
        }
        if self.stall_window == 0 {
            return Err(Invalid::new("stall_window", "must be at least 1"));
        }
        Ok(())
    }

    /// Weights and tolerances positive, the prediction and improvement floors nonnegative,
    /// the time limit positive.
    fn magnitudes_in_range(&self) -> Result<(), Invalid> {
        for (name, v) in [
            ("trust_weight", self.trust_weight),
            ("virtual_control_weight", self.virtual_control_weight),
            (
                "min_virtual_control_weight",
                self.min_virtual_control_weight,
            ),
            ("slack_weight", self.slack_weight),
            ("recovery_weight", self.recovery_weight),
            ("step_tolerance", self.step_tolerance),
            ("defect_tolerance", self.defect_tolerance),
            ("path_tolerance", self.path_tolerance),
            ("qp_tolerance", self.qp_tolerance),
            ("qp_refinement_tolerance", self.qp_refinement_tolerance),
            ("min_trust_weight", self.min_trust_weight),
            ("max_trust_weight", self.max_trust_weight),
        ] {
            require_positive(name, v)?;
        }
        for (name, v) in [
            ("cost_tolerance", self.cost_tolerance),
            ("residual_tolerance", self.residual_tolerance),
            ("stall_improvement", self.stall_improvement),
            ("negligible_prediction", self.negligible_prediction),
            ("stationary_prediction", self.stationary_prediction),
        ] {
            require_nonnegative(name, v)?;
        }
        if self.time_limit_s.is_nan() || self.time_limit_s <= 0.0 {
            return Err(Invalid::new(
                "time_limit_s",
                format!(
                    "must be positive (inf: no limit), got {}",
                    self.time_limit_s
                ),
            ));
        }
        Ok(())
    }

    /// 0 < accept_ratio ≤ shrink_ratio ≤ expand_ratio < 1, the trust and penalty factors on
    /// the right side of 1, the trust weight within its bounds, the penalty floor below its
    /// cap.
    fn ratios_in_order(&self) -> Result<(), Invalid> {
        require_within(
            "accept_ratio",
            self.accept_ratio,
            f64::MIN_POSITIVE,
            self.shrink_ratio,
        )?;
        require_within(
            "shrink_ratio",
            self.shrink_ratio,
            self.accept_ratio,
            self.expand_ratio,
        )?;
        require_within(
            "expand_ratio",
            self.expand_ratio,
            self.shrink_ratio,
            1.0 - f64::EPSILON,
        )?;
        require_within("soc_ratio", self.soc_ratio, f64::MIN_POSITIVE, 1.0)?;
        require_within(
            "expand_factor",
            self.expand_factor,
            f64::MIN_POSITIVE,
            1.0 - f64::EPSILON,
        )?;
        require_within(
            "penalty_decrease_limit",
            self.penalty_decrease_limit,
            f64::MIN_POSITIVE,
            1.0,
        )?;
        for (name, v) in [
            ("shrink_factor", self.shrink_factor),
            ("reject_factor", self.reject_factor),
            ("loose_trust_factor", self.loose_trust_factor),
            ("penalty_multiplier_factor", self.penalty_multiplier_factor),
            ("penalty_escalation_factor", self.penalty_escalation_factor),
        ] {
            require_within(name, v, 1.0, f64::MAX)?;
        }
        if self.min_trust_weight > self.trust_weight || self.trust_weight >= self.max_trust_weight {
            return Err(Invalid::new(
                "trust_weight",
                format!(
                    "must lie within min_trust_weight ({:e}) and below max_trust_weight ({:e}), got {:e}",
                    self.min_trust_weight, self.max_trust_weight, self.trust_weight
                ),
            ));
        }
        if self.min_virtual_control_weight > self.virtual_control_weight {
            return Err(Invalid::new(
                "min_virtual_control_weight",
                "must not exceed virtual_control_weight",
            ));
        }
        if self.virtual_control_cap.is_nan()
            || self.virtual_control_cap < self.virtual_control_weight
        {
            return Err(Invalid::new(
                "virtual_control_cap",
                "must be at least virtual_control_weight",
            ));
        }
        Ok(())
    }
}

impl Validate for ScpSettings {
    /// Every setting within its range: positive weights and tolerances, 0 < accept_ratio ≤
    /// shrink_ratio ≤ expand_ratio < 1, trust factors on the right side of 1, bounded
    /// iteration counts.
    fn validate(&self) -> Result<(), Invalid> {
        self.counts_in_range()?;
        self.magnitudes_in_range()?;
        self.ratios_in_order()
    }
}

impl Default for ScpSettings {
    fn default() -> Self {
        Self {
            qp_solver: QpSolver::Clarabel,
            max_iterations: 100,
            trust_weight: 1.0,
            virtual_control_weight: 1e2,
            min_virtual_control_weight: 1e-2,
            virtual_control_cap: 1e2,
            slack_weight: 1e2,
            recovery_weight: 1e-3,
            step_tolerance: 1e-6,
            defect_tolerance: 1e-6,
            path_tolerance: 1e-6,
            cost_tolerance: 1e-6,
            residual_tolerance: 0.0,
            stall_window: 5,
            regularization_residuals: false,
            qp_max_iterations: 200,
            qp_tolerance: 1e-8,
            qp_refinement_tolerance: 1e-10,
            min_trust_weight: 1e-6,
            expand_ratio: 0.75,
            exact_hessian: true,
            second_order_correction: true,
            time_limit_s: f64::INFINITY,
            stall_after: 0,
            stall_improvement: 1e-3,
            accept_ratio: 0.1,
            negligible_prediction: 1e-12,
            soc_ratio: 0.5,
            shrink_ratio: 0.25,
            expand_factor: 0.5,
            shrink_factor: 2.0,
            reject_factor: 3.0,
            max_trust_weight: 1e12,
            loose_trust_factor: 1e2,
            stationary_prediction: 1e-10,
            penalty_multiplier_factor: 2.0,
            penalty_decrease_limit: 0.5,
            penalty_escalations: 0,
            penalty_escalation_factor: 1e2,
        }
    }
}

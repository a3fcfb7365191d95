//! Gauss pseudospectral transcription on an hp mesh, solved by sequential convex programming
//! (penalized trust region with virtual control, PTR/SCvx style) with Clarabel for every
//! convex subproblem.
//!
//! Transcription (Benson/Huntington GPM, per segment): the state is a polynomial through the
//! segment's start point and its N Legendre–Gauss points; the dynamics are collocated at the
//! Gauss points, Σ_m D_jm X_m = (Δs/2)·T·f(X_j, U_j, t_j), and the segment's end point is given
//! by Gauss quadrature, X_end = X_start + (Δs/2)·T·Σ_j w_j f_j. Segment end points are shared
//! variables, which makes the state continuous. T = t_f − t_0.
//!
//! Each SCP iteration linearizes dynamics and path constraints at the current iterate z̄ and
//! solves
//!
//!   min  J_lin(z) + ½‖ρ̄ + J_ρ(z − z̄)‖² + w_tr‖z − z̄‖² + w_vc‖ν‖₁ + w_s Σ s
//!   s.t. linearized defects = ν,  linearized path constraints within bounds ± s,
//!        boundary conditions, bounds,
//!
//! in variables scaled to O(1) by their bounds. The quadratic trust-region penalty keeps P
//! positive definite; the ℓ1 virtual control ν keeps every subproblem feasible while the
//! linearization is poor and vanishes at a converged, feasible solution. The Clarabel solver
//! is built once, on the first iteration, and then only updated (`update_P/q/A/b`, fixed
//! sparsity pattern, explicit zeros kept, presolve off).

// Index loops over nodes, states and rows mirror the equations; iterator chains would hide
// which index is which.
#![allow(clippy::needless_range_loop)]

use super::mesh::{Mesh, MeshError, Segment, build_segments};
use super::problem::{Boundary, FinalTime, InitialGuess, OptimalControlProblem, ProblemSpec};
use super::sparse::{Pattern, Values};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use num_dual::Dual64;
use std::time::Instant;

/// Settings of the sequential convex solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScpSettings {
    /// Maximum SCP iterations.
    pub max_iterations: usize,
    /// Weight of the quadratic trust-region penalty w_tr (scaled variables).
    pub trust_weight: f64,
    /// Weight of the ℓ1 virtual-control penalty w_vc.
    pub virtual_control_weight: f64,
    /// Smallest per-row penalty: each collocation row's penalty follows twice its multiplier
    /// between this and `virtual_control_weight`.
    pub min_virtual_control_weight: f64,
    /// Weight of the ℓ1 path-constraint slack penalty.
    pub slack_weight: f64,
    /// Weight of the ℓ1 penalty on path-constraint violations within the recovery window
    /// ([`ProblemSpec::path_recovery_s`]): there the violation is part of the objective, not a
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
    /// The trust region widens (its weight halves) after a step whose ratio of actual to
    /// predicted merit reduction exceeds this; between 0.25 and this it stays. 0.75 is the
    /// textbook value (Nocedal & Wright, Alg. 4.1); at 0.5 the 12-state re-entry solves
    /// alternate accepted and rejected steps (measured in docs/trajectory.md).
    pub expand_ratio: f64,
    /// Try a second-order correction when a step's ratio is below 0.5 (one more QP solve).
    pub second_order_correction: bool,
    /// Add the Hessian of the Lagrangian (projected on the PSD cone, node by node) to the
    /// subproblem, with the multipliers of the previous subproblem: a regularized SQP. Off,
    /// the method is first-order SCP with Gauss–Newton costs.
    pub exact_hessian: bool,
    /// Wall-time budget of the solve, s (∞: none); checked before each subproblem, so a solve
    /// overruns it by at most one iteration. A solve that runs out ends with
    /// [`Status::TimeLimit`]. With a finite budget the result can depend on the machine.
    pub time_limit_s: f64,
    /// A solve whose iterate is still infeasible after this many accepted iterations (≥ 2) and
    /// whose merit improved by less than `stall_improvement` (relative) over the last half of
    /// them ends with [`Status::Stalled`]: it is not converging, and every further iteration
    /// only costs time. 0: never.
    pub stall_after: usize,
    /// Relative merit improvement below which an infeasible solve counts as stalled.
    pub stall_improvement: f64,
}

impl Default for ScpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            trust_weight: 1.0,
            virtual_control_weight: 1e2,
            min_virtual_control_weight: 1e-2,
            slack_weight: 1e2,
            recovery_weight: 1e-3,
            step_tolerance: 1e-6,
            defect_tolerance: 1e-6,
            path_tolerance: 1e-6,
            cost_tolerance: 1e-6,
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
        }
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Converged to a point satisfying dynamics, path constraints and bounds.
    Converged,
    /// The iteration limit came first; the last iterate is returned but is not a solution.
    IterationLimit,
    /// The iterates stopped moving while dynamics or path constraints stayed violated.
    Infeasible,
    /// A subproblem failed or the iterate became non-finite.
    NumericalFailure,
    /// The wall-time budget ran out first ([`ScpSettings::time_limit_s`]).
    TimeLimit,
    /// The merit stopped improving while the iterate was infeasible
    /// ([`ScpSettings::stall_after`]).
    Stalled,
}

impl Status {
    /// Lower-case name for files and tables.
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::IterationLimit => "iteration_limit",
            Status::Infeasible => "infeasible",
            Status::NumericalFailure => "numerical_failure",
            Status::TimeLimit => "time_limit",
            Status::Stalled => "stalled",
        }
    }
}

impl From<Status> for reentry_schema::ReplanStatus {
    fn from(s: Status) -> Self {
        use reentry_schema::ReplanStatus as R;
        match s {
            Status::Converged => R::Converged,
            Status::IterationLimit => R::IterationLimit,
            Status::Infeasible => R::Infeasible,
            Status::NumericalFailure => R::NumericalFailure,
            Status::TimeLimit => R::TimeLimit,
            Status::Stalled => R::Stalled,
        }
    }
}

/// One SCP iteration, for diagnostics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationLog {
    /// Cost at the iterate after this iteration's step.
    pub cost: f64,
    /// Largest scaled dynamics defect there.
    pub max_defect: f64,
    /// Largest path-constraint violation there.
    pub max_path_violation: f64,
    /// Largest scaled step of this iteration.
    pub step: f64,
    /// ℓ1 norm of the subproblem's virtual control.
    pub virtual_control: f64,
    /// Clarabel iterations.
    pub qp_iterations: u32,
    /// Clarabel wall time, s.
    pub qp_wall_s: f64,
    /// Trust-region weight used for this iteration's subproblem.
    pub trust_weight: f64,
    /// Actual over predicted merit reduction.
    pub ratio: f64,
    /// Merit reduction the subproblem predicted (scaled cost units).
    pub predicted: f64,
    /// Whether the step was taken.
    pub accepted: bool,
}

/// What the solver returns.
#[derive(Debug, Clone)]
pub struct Solution<const NX: usize, const NU: usize> {
    /// How the solve ended.
    pub status: Status,
    /// A sentence on why, when not converged.
    pub message: String,
    /// Cost J at the returned iterate (unscaled).
    pub cost: f64,
    /// SCP iterations.
    pub iterations: usize,
    /// Wall time of the whole solve, s.
    pub wall_s: f64,
    /// Largest scaled dynamics defect.
    pub max_defect: f64,
    /// Largest path-constraint violation.
    pub max_path_violation: f64,
    /// Initial time, s.
    pub t0_s: f64,
    /// Final time, s.
    pub tf_s: f64,
    /// Times of the segment boundary points (segments + 1), s.
    pub boundary_times_s: Vec<f64>,
    /// States at the segment boundary points.
    pub boundary_states: Vec<[f64; NX]>,
    /// Times of the collocation points, s.
    pub node_times_s: Vec<f64>,
    /// States at the collocation points.
    pub node_states: Vec<[f64; NX]>,
    /// Controls at the collocation points.
    pub node_controls: Vec<[f64; NU]>,
    /// Per-iteration log.
    pub history: Vec<IterationLog>,
    /// The scale each state was solved in: the half range of its bounds, the problem's own
    /// [`ProblemSpec::state_scale`], or, for a state without both bounds, the guess's half
    /// range.
    pub state_scale: [f64; NX],
    /// The same for the controls.
    pub control_scale: [f64; NU],
    segs: Vec<Segment>,
}

impl<const NX: usize, const NU: usize> Solution<NX, NU> {
    /// All points (boundary and collocation) in time order: (t, x).
    pub fn points(&self) -> Vec<(f64, [f64; NX])> {
        let mut out = Vec::with_capacity(self.node_times_s.len() + self.boundary_times_s.len());
        for (k, seg) in self.segs.iter().enumerate() {
            out.push((self.boundary_times_s[k], self.boundary_states[k]));
            for j in 0..seg.tau.len() {
                out.push((
                    self.node_times_s[seg.first + j],
                    self.node_states[seg.first + j],
                ));
            }
        }
        let last = self.boundary_times_s.len() - 1;
        out.push((self.boundary_times_s[last], self.boundary_states[last]));
        out
    }

    fn locate(&self, t: f64) -> (usize, f64) {
        let span = self.tf_s - self.t0_s;
        let s = ((t - self.t0_s) / span).clamp(0.0, 1.0);
        let k = self
            .segs
            .iter()
            .rposition(|seg| seg.s0 <= s)
            .unwrap_or(0)
            .min(self.segs.len() - 1);
        let seg = &self.segs[k];
        (k, ((s - seg.s0) / seg.half - 1.0).clamp(-1.0, 1.0))
    }

    /// The state at time `t` (clamped to [t0, tf]): the segment's polynomial through its
    /// start point, its Gauss points and its end point.
    pub fn state_at(&self, t: f64) -> [f64; NX] {
        let (k, tau) = self.locate(t);
        let seg = &self.segs[k];
        let n = seg.tau.len();
        let mut w = vec![0.0; n + 2];
        super::legendre::interpolation_weights(&seg.state_support, &seg.state_bary, tau, &mut w);
        let nodes = &self.node_states[seg.first..seg.first + n];
        let (start, end) = (&self.boundary_states[k], &self.boundary_states[k + 1]);
        std::array::from_fn(|i| {
            let inner: f64 = nodes.iter().zip(&w[1..=n]).map(|(x, wj)| x[i] * wj).sum();
            w[0] * start[i] + inner + w[n + 1] * end[i]
        })
    }

    /// The control at time `t`: the segment's polynomial through its Gauss points.
    pub fn control_at(&self, t: f64) -> [f64; NU] {
        let (k, tau) = self.locate(t);
        let seg = &self.segs[k];
        let n = seg.tau.len();
        let mut w = vec![0.0; n];
        super::legendre::interpolation_weights(&seg.tau, &seg.control_bary, tau, &mut w);
        let nodes = &self.node_controls[seg.first..seg.first + n];
        std::array::from_fn(|i| nodes.iter().zip(&w).map(|(u, wj)| u[i] * wj).sum())
    }

    /// The final state (end point of the last segment).
    pub fn final_state(&self) -> [f64; NX] {
        *self.boundary_states.last().expect("at least one segment")
    }

    /// This solution resampled as an initial guess (for re-solving a changed problem).
    pub fn as_guess(&self) -> InitialGuess<NX, NU> {
        let pts = self.points();
        InitialGuess {
            times_s: pts.iter().map(|p| p.0).collect(),
            states: pts.iter().map(|p| p.1).collect(),
            controls: pts.iter().map(|p| self.control_at(p.0)).collect(),
        }
    }
}

/// Errors that prevent a solve from starting.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GpmError {
    /// The mesh is unusable.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The problem data are inconsistent.
    #[error("problem specification: {0}")]
    Spec(String),
    /// Clarabel refused the problem.
    #[error("Clarabel: {0}")]
    Solver(String),
}

/// Derivatives of the problem functions at one collocation point.
#[derive(Debug, Clone)]
struct NodeEval<const NX: usize, const NU: usize> {
    x: [f64; NX],
    u: [f64; NU],
    t: f64,
    f: [f64; NX],
    fx: [[f64; NX]; NX],
    fu: [[f64; NU]; NX],
    ft: [f64; NX],
    g: Vec<f64>,
    gx: Vec<[f64; NX]>,
    gu: Vec<[f64; NU]>,
    gt: Vec<f64>,
    l: f64,
    lx: [f64; NX],
    lu: [f64; NU],
    lt: f64,
    r: Vec<f64>,
    rx: Vec<[f64; NX]>,
    ru: Vec<[f64; NU]>,
    rt: Vec<f64>,
}

/// Derivatives of the boundary cost terms.
#[derive(Debug, Clone)]
struct BoundaryEval<const NX: usize> {
    phi: f64,
    phi_x0: [f64; NX],
    phi_xf: [f64; NX],
    phi_tf: f64,
    r: Vec<f64>,
    rx: Vec<[f64; NX]>,
    rt: Vec<f64>,
}

/// Which Jacobian entries can be nonzero (found by evaluating at sample points).
#[derive(Debug, Clone)]
struct Masks<const NX: usize, const NU: usize> {
    fx: [[bool; NX]; NX],
    fu: [[bool; NU]; NX],
    ft: [bool; NX],
    gx: Vec<[bool; NX]>,
    gu: Vec<[bool; NU]>,
    gt: Vec<bool>,
    rx: [bool; NX],
    ru: [bool; NU],
    rt: bool,
    mx: [bool; NX],
}

/// Where the assembly writes: pattern registration or value filling, in one traversal so the
/// two always agree.
trait Sink {
    fn put(&mut self, row: usize, col: usize, v: f64);
}

impl Sink for Pattern {
    fn put(&mut self, row: usize, col: usize, _v: f64) {
        self.add(row, col);
    }
}

struct Fill<'a> {
    slot: &'a mut [f64],
    next: usize,
}

impl Sink for Fill<'_> {
    fn put(&mut self, _row: usize, _col: usize, v: f64) {
        self.slot[self.next] = v;
        self.next += 1;
    }
}

/// Clarabel and its data, built on the first iteration.
struct Qp {
    solver: Option<DefaultSolver<f64>>,
    a: Values,
    p: Values,
    a_csc: CscMatrix<f64>,
    p_csc: CscMatrix<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
}

impl Qp {
    /// ½ δᵀPδ + qᵀδ with P given by its upper triangle.
    fn objective(&self, d: &[f64]) -> f64 {
        let p = &self.p_csc;
        let mut v = 0.0;
        for c in 0..p.n {
            for k in p.colptr[c]..p.colptr[c + 1] {
                let r = p.rowval[k];
                let pv = self.p.nz[k];
                v += if r == c {
                    0.5 * pv * d[r] * d[r]
                } else {
                    pv * d[r] * d[c]
                };
            }
        }
        v + self.q.iter().zip(d).map(|(q, d)| q * d).sum::<f64>()
    }
}

/// A Gauss pseudospectral transcription of one problem shape, reusable across solves (new
/// boundary values, bounds, parameters or guesses) with the same structure.
pub struct Gpm<const NX: usize, const NU: usize> {
    mesh: Mesh,
    segs: Vec<Segment>,
    n_nodes: usize,
    n_seg: usize,
    np: usize,
    nlr: usize,
    nmr: usize,
    has_lagrange: bool,
    has_mayer: bool,
    sx: [f64; NX],
    cx: [f64; NX],
    su: [f64; NU],
    cu: [f64; NU],
    st: f64,
    ct: f64,
    masks: Option<Masks<NX, NU>>,
    n_core: usize,
    n_dyn: usize,
    /// Rows with virtual control: the collocation rows.
    n_vc: usize,
    n_var: usize,
    n_eq: usize,
    n_ineq: usize,
    spec: ProblemSpec<NX, NU>,
    settings: ScpSettings,
    trust_weight: f64,
    qp: Option<Qp>,
    /// Local (x, u) indices that appear in some second derivative of the dynamics, path
    /// constraints or Lagrange term.
    hess_vars: Vec<usize>,
    /// Rows (upper, lower) of each node's path constraints.
    path_rows: Vec<(Option<usize>, Option<usize>)>,
    /// Multipliers of the last accepted subproblem.
    duals: Option<Vec<f64>>,
    /// ℓ1 penalty weight of each collocation row's defect (merit and virtual control).
    row_penalty: Vec<f64>,
}

impl<const NX: usize, const NU: usize> Gpm<NX, NU> {
    /// A transcription of `spec` on `mesh`.
    pub fn new(
        spec: &ProblemSpec<NX, NU>,
        mesh: &Mesh,
        settings: ScpSettings,
    ) -> Result<Self, GpmError> {
        mesh.validate()?;
        check_spec(spec)?;
        let segs = build_segments(mesh);
        let n_nodes = mesh.total_nodes();
        let n_seg = mesh.segments();
        let (sx, cx) = scales(
            &spec.state_bounds.lower,
            &spec.state_bounds.upper,
            spec.state_scale,
        );
        let (su, cu) = scales(
            &spec.control_bounds.lower,
            &spec.control_bounds.upper,
            spec.control_scale,
        );
        let (st, ct) = match spec.final_time {
            FinalTime::Fixed(tf) => (1.0, tf),
            FinalTime::Free { lower, upper } => (0.5 * (upper - lower), 0.5 * (upper + lower)),
        };
        let n_core = NX * (n_seg + 1 + n_nodes) + NU * n_nodes + 1;
        let n_dyn = NX * (n_nodes + n_seg);
        Ok(Self {
            mesh: mesh.clone(),
            segs,
            n_nodes,
            n_seg,
            np: 0,
            nlr: 0,
            nmr: 0,
            has_lagrange: false,
            has_mayer: false,
            sx,
            cx,
            su,
            cu,
            st,
            ct,
            masks: None,
            n_core,
            n_dyn,
            n_vc: NX * n_nodes,
            n_var: 0,
            n_eq: 0,
            n_ineq: 0,
            spec: spec.clone(),
            settings,
            trust_weight: settings.trust_weight,
            qp: None,
            hess_vars: Vec::new(),
            path_rows: Vec::new(),
            duals: None,
            row_penalty: Vec::new(),
        })
    }

    /// The mesh.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    // ----- variable layout (scaled vector z) -----
    fn vb(&self, k: usize, i: usize) -> usize {
        k * NX + i
    }
    fn vx(&self, g: usize, i: usize) -> usize {
        NX * (self.n_seg + 1) + g * NX + i
    }
    fn vu(&self, g: usize, l: usize) -> usize {
        NX * (self.n_seg + 1 + self.n_nodes) + g * NU + l
    }
    fn vt(&self) -> usize {
        self.n_core - 1
    }
    fn vnu_plus(&self, r: usize) -> usize {
        self.n_core + r
    }
    fn vnu_minus(&self, r: usize) -> usize {
        self.n_core + self.n_vc + r
    }
    fn vslack(&self, g: usize, p: usize) -> usize {
        self.n_core + 2 * self.n_vc + g * self.np + p
    }

    fn tf_of(&self, z: &[f64]) -> f64 {
        self.st * z[self.vt()] + self.ct
    }
    fn x_of(&self, z: &[f64], g: usize) -> [f64; NX] {
        std::array::from_fn(|i| self.sx[i] * z[self.vx(g, i)] + self.cx[i])
    }
    fn b_of(&self, z: &[f64], k: usize) -> [f64; NX] {
        std::array::from_fn(|i| self.sx[i] * z[self.vb(k, i)] + self.cx[i])
    }
    fn u_of(&self, z: &[f64], g: usize) -> [f64; NU] {
        std::array::from_fn(|l| self.su[l] * z[self.vu(g, l)] + self.cu[l])
    }

    /// Solve from `guess`. `spec` may differ from the one given to [`Gpm::new`] in values
    /// (boundary values, bounds, final-time bounds) but not in structure (which components are
    /// fixed, bounded or free, which bounds are finite, fixed or free final time).
    pub fn solve<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        spec: &ProblemSpec<NX, NU>,
        guess: &InitialGuess<NX, NU>,
    ) -> Result<Solution<NX, NU>, GpmError> {
        let start = Instant::now();
        check_spec(spec)?;
        if !same_structure(&self.spec, spec) {
            return Err(GpmError::Spec(
                "the problem's structure differs from the one this transcription was built for"
                    .into(),
            ));
        }
        self.spec = spec.clone();
        if self.masks.is_none() {
            self.np = problem.path_count();
            self.nlr = problem.lagrange_residual_count();
            self.nmr = problem.mayer_residual_count();
            // A problem has a term or has not; asked once, at the guess's first point.
            let (x0g, u0g, t0g) = (
                guess.states.first().copied().unwrap_or([0.0; NX]),
                guess.controls.first().copied().unwrap_or([0.0; NU]),
                guess.times_s.first().copied().unwrap_or(spec.t0_s),
            );
            let xfg = guess.states.last().copied().unwrap_or(x0g);
            let tfg = guess.times_s.last().copied().unwrap_or(t0g);
            self.has_lagrange = problem.lagrange(&x0g, &u0g, t0g).is_some();
            self.has_mayer = problem.mayer(&x0g, &xfg, tfg).is_some();
            // A component without finite bounds or a given scale is scaled by the guess: a
            // problem posed in feet or in millimetres must not meet the QP solver at scale 1.
            let bx = &spec.state_bounds;
            for i in 0..NX {
                if spec.state_scale.is_none() && !bounded(bx.lower[i], bx.upper[i]) {
                    (self.sx[i], self.cx[i]) = guess_scale(guess.states.iter().map(|x| x[i]));
                }
            }
            let bu = &spec.control_bounds;
            for l in 0..NU {
                if spec.control_scale.is_none() && !bounded(bu.lower[l], bu.upper[l]) {
                    (self.su[l], self.cu[l]) = guess_scale(guess.controls.iter().map(|u| u[l]));
                }
            }
            self.masks = Some(self.detect(problem, guess));
            self.hess_vars = if self.settings.exact_hessian {
                self.detect_hessian(problem, guess)
            } else {
                Vec::new()
            };
        } else if self.np != problem.path_count()
            || self.nlr != problem.lagrange_residual_count()
            || self.nmr != problem.mayer_residual_count()
        {
            return Err(GpmError::Spec(
                "the problem's function counts changed".into(),
            ));
        }
        self.n_var = self.n_core + 2 * self.n_vc + self.np * self.n_nodes;

        let mut z = self.initial_point(guess);
        let mut nodes = self.eval_nodes(problem, &z);
        let mut bnd = self.eval_boundary(problem, &z);
        let (mut defect, defect_sum) = self.defects(&z, &nodes);
        let (mut path_viol, viol_sum) = self.path_violation(problem, &nodes);
        let mut merit = self.merit(&z, &nodes, &bnd, defect_sum, viol_sum);
        let mut history = Vec::new();
        let mut status = Status::IterationLimit;
        let mut message = format!(
            "no convergence within {} iterations",
            self.settings.max_iterations
        );
        self.trust_weight = self.settings.trust_weight;
        self.duals = None;
        self.row_penalty = vec![self.settings.virtual_control_weight; self.n_vc];
        let mut accepted_merits: Vec<f64> = Vec::new();
        // The merit itself at each accepted iterate (the stall test of infeasible solves).
        let mut merit_history: Vec<f64> = Vec::new();
        let tol = self.settings;
        for it in 0..self.settings.max_iterations {
            if start.elapsed().as_secs_f64() > self.settings.time_limit_s {
                status = Status::TimeLimit;
                message = format!(
                    "wall-time budget of {:.1} s spent after {it} iterations",
                    self.settings.time_limit_s
                );
                break;
            }
            if !z.iter().all(|v| v.is_finite()) || !merit.is_finite() {
                status = Status::NumericalFailure;
                message = format!("non-finite iterate at iteration {it}");
                break;
            }
            self.update_qp(problem, &z, &nodes, &bnd)?;
            let t_qp = Instant::now();
            let qp = self.qp.as_mut().expect("built above");
            let solver = qp.solver.as_mut().expect("built above");
            solver.solve();
            let qp_wall = t_qp.elapsed().as_secs_f64();
            let qp_status = solver.solution.status;
            let qp_iters = solver.info.iterations;
            if !matches!(qp_status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
                status = if matches!(
                    qp_status,
                    SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                ) {
                    Status::Infeasible
                } else {
                    Status::NumericalFailure
                };
                message = format!("subproblem {it} ended with Clarabel status {qp_status:?}");
                break;
            }
            let delta: Vec<f64> = solver.solution.x.clone();
            let z_new: Vec<f64> = (0..self.n_var)
                .map(|i| {
                    if i < self.n_core {
                        z[i] + delta[i]
                    } else {
                        delta[i]
                    }
                })
                .collect();
            // Model merit at the subproblem's solution: J(z̄) plus the change of the QP
            // objective, less the trust-region penalty (which is not part of the merit).
            let step_sq: f64 = delta[..self.n_core].iter().map(|d| d * d).sum();
            let dq = qp.objective(&delta);
            let model = self.cost(&z, &nodes, &bnd) / self.spec.cost_scale + dq
                - self.trust_weight * step_sq;
            let vc: f64 = (0..2 * self.n_vc)
                .map(|r| z_new[self.n_core + r].abs())
                .sum();
            let mut z_new = z_new;
            let mut nodes_new = self.eval_nodes(problem, &z_new);
            let mut bnd_new = self.eval_boundary(problem, &z_new);
            let (mut d_new, dsum_new) = self.defects(&z_new, &nodes_new);
            let (mut v_new, vsum_new) = self.path_violation(problem, &nodes_new);
            let mut merit_new = self.merit(&z_new, &nodes_new, &bnd_new, dsum_new, vsum_new);
            let predicted = merit - model;
            if std::env::var_os("REENTRY_GPM_DEBUG").is_some() {
                eprintln!(
                    "it {it}: merit {merit:.9e} model {model:.9e} new {merit_new:.9e} dq {dq:.3e} w·step² {:.3e}",
                    self.trust_weight * step_sq,
                );
            }
            let mut actual = merit - merit_new;
            let mut ratio = if predicted > 0.0 {
                actual / predicted
            } else {
                f64::NAN
            };
            // Second-order correction against the Maratos effect: when the curvature of the
            // constraints spoils the step, re-solve with the constraints shifted by their
            // second-order residual at the trial point (same matrices, new b).
            if predicted > 0.0
                && (ratio.is_nan() || ratio < 0.5)
                && self.settings.second_order_correction
            {
                let z_soc = self.second_order_correction(&z, &nodes, &delta, &z_new, &nodes_new)?;
                if let Some(z_soc) = z_soc {
                    let n_soc = self.eval_nodes(problem, &z_soc);
                    let b_soc = self.eval_boundary(problem, &z_soc);
                    let (d_soc, ds_soc) = self.defects(&z_soc, &n_soc);
                    let (v_soc, vs_soc) = self.path_violation(problem, &n_soc);
                    let m_soc = self.merit(&z_soc, &n_soc, &b_soc, ds_soc, vs_soc);
                    if std::env::var_os("REENTRY_GPM_DEBUG").is_some() {
                        eprintln!(
                            "  soc: merit {m_soc:.9e} (trial {merit_new:.9e}) defect {d_soc:.2e} (trial {d_new:.2e})"
                        );
                    }
                    if m_soc.is_finite() && m_soc < merit_new {
                        z_new = z_soc;
                        nodes_new = n_soc;
                        bnd_new = b_soc;
                        d_new = d_soc;
                        v_new = v_soc;
                        merit_new = m_soc;
                        actual = merit - merit_new;
                        ratio = actual / predicted;
                    }
                }
            }
            let step = (0..self.n_core)
                .map(|i| (z_new[i] - z[i]).abs())
                .fold(0.0, f64::max);
            // The first step is always taken: it is the one that brings the guess onto the
            // linear constraints (boundary conditions, segment end points), a move the trust
            // region cannot shorten and the merit may well dislike.
            let accept = merit_new.is_finite()
                && (it == 0 || ratio >= 0.1 || predicted <= 1e-12 * (1.0 + merit.abs()));
            history.push(IterationLog {
                cost: self.cost(&z_new, &nodes_new, &bnd_new),
                max_defect: d_new,
                max_path_violation: v_new,
                step,
                virtual_control: vc,
                qp_iterations: qp_iters,
                qp_wall_s: qp_wall,
                trust_weight: self.trust_weight,
                ratio,
                predicted,
                accepted: accept,
            });
            if accept {
                if self.settings.exact_hessian {
                    let qp = self
                        .qp
                        .as_ref()
                        .and_then(|q| q.solver.as_ref())
                        .expect("built");
                    self.duals = Some(qp.solution.z.clone());
                    if std::env::var_os("REENTRY_GPM_DEBUG").is_some() {
                        let y = &qp.solution.z;
                        let ymax = y[..self.n_vc].iter().fold(0.0f64, |a, v| a.max(v.abs()));
                        let ysum: f64 = y[..self.n_vc].iter().map(|v| v.abs()).sum();
                        eprintln!("duals: max |y_coll| {ymax:.3e}, sum {ysum:.3e}");
                    }
                }
                z = z_new;
                nodes = nodes_new;
                bnd = bnd_new;
                defect = d_new;
                path_viol = v_new;
                merit = merit_new;
                // Exact-penalty weights per row: above each multiplier, so the merit still has
                // its minimum at the solution, but no larger, so that second-order defects of
                // rows that hardly matter do not throttle every step.
                if let Some(y) = &self.duals {
                    let w = self.settings.virtual_control_weight;
                    let floor = self.settings.min_virtual_control_weight.min(w);
                    for r in 0..self.n_vc {
                        // Decrease by at most half per iteration: early multipliers are
                        // rough, and a penalty that collapses lets the iterates wander.
                        let target = (2.0 * y[r].abs()).max(0.5 * self.row_penalty[r]);
                        self.row_penalty[r] = target.clamp(floor, w);
                    }
                    let (_, dpen) = self.defects(&z, &nodes);
                    let (_, vsum) = self.path_violation(problem, &nodes);
                    merit = self.merit(&z, &nodes, &bnd, dpen, vsum);
                }
                if ratio > tol.expand_ratio {
                    self.trust_weight = (self.trust_weight * 0.5).max(tol.min_trust_weight);
                } else if ratio < 0.25 {
                    self.trust_weight *= 2.0;
                }
            } else {
                self.trust_weight *= 3.0;
                if self.trust_weight > 1e12 {
                    status = Status::NumericalFailure;
                    message = "the trust region collapsed: no step improves the merit".into();
                    break;
                }
                continue;
            }
            let feasible = defect <= tol.defect_tolerance && path_viol <= tol.path_tolerance;
            let watched = if tol.regularization_residuals {
                self.primary_cost(&z, &nodes, &bnd) / self.spec.cost_scale
                    + self.recovery_penalty(problem, &nodes)
            } else {
                merit
            };
            accepted_merits.push(watched);
            merit_history.push(merit);
            let n_acc = accepted_merits.len();
            let stalled = n_acc > tol.stall_window
                && (accepted_merits[n_acc - 1 - tol.stall_window] - watched).abs()
                    <= tol.cost_tolerance * (1.0 + watched.abs());
            if feasible && stalled {
                status = Status::Converged;
                message.clear();
                break;
            }
            // Not converging: infeasible, and the merit (all of it: the penalties measure the
            // infeasibility) flat over the last half of `stall_after` accepted iterations.
            let n_m = merit_history.len();
            let span = tol.stall_after.div_ceil(2);
            if !feasible
                && tol.stall_after > 0
                && n_m >= tol.stall_after
                && merit_history[n_m - 1 - span] - merit
                    <= tol.stall_improvement * (1.0 + merit.abs())
            {
                status = Status::Stalled;
                message = format!(
                    "merit flat over {span} accepted iterations with dynamics defect \
                     {defect:.3e} and path violation {path_viol:.3e}"
                );
                break;
            }
            // A small step or a vanishing predicted reduction means stationarity only while the
            // trust region is not what holds the step back.
            let loose = self.trust_weight <= 1e2 * tol.trust_weight;
            let still =
                loose && (step <= tol.step_tolerance || predicted <= 1e-10 * (1.0 + merit.abs()));
            if still {
                if feasible {
                    status = Status::Converged;
                    message.clear();
                } else {
                    status = Status::Infeasible;
                    message = format!(
                        "iterates stopped moving with dynamics defect {defect:.3e} and path \
                         violation {path_viol:.3e}"
                    );
                }
                break;
            }
        }
        let cost = self.cost(&z, &nodes, &bnd);
        Ok(self.solution(
            z,
            &nodes,
            status,
            message,
            cost,
            history,
            defect,
            path_viol,
            start.elapsed().as_secs_f64(),
        ))
    }

    #[allow(clippy::too_many_arguments)]
    fn solution(
        &self,
        z: Vec<f64>,
        nodes: &[NodeEval<NX, NU>],
        status: Status,
        message: String,
        cost: f64,
        history: Vec<IterationLog>,
        defect: f64,
        path_viol: f64,
        wall_s: f64,
    ) -> Solution<NX, NU> {
        let tf = self.tf_of(&z);
        let t0 = self.spec.t0_s;
        Solution {
            status,
            message,
            cost,
            iterations: history.len(),
            wall_s,
            max_defect: defect,
            max_path_violation: path_viol,
            t0_s: t0,
            tf_s: tf,
            boundary_times_s: self
                .mesh
                .breaks
                .iter()
                .map(|s| t0 + s * (tf - t0))
                .collect(),
            boundary_states: (0..=self.n_seg).map(|k| self.b_of(&z, k)).collect(),
            node_times_s: nodes.iter().map(|n| n.t).collect(),
            node_states: nodes.iter().map(|n| n.x).collect(),
            node_controls: nodes.iter().map(|n| n.u).collect(),
            history,
            state_scale: self.sx,
            control_scale: self.su,
            segs: self.segs.clone(),
        }
    }

    fn initial_point(&self, guess: &InitialGuess<NX, NU>) -> Vec<f64> {
        let mut z = vec![0.0; self.n_var];
        let t0 = self.spec.t0_s;
        let tf = match self.spec.final_time {
            FinalTime::Fixed(tf) => tf,
            FinalTime::Free { lower, upper } => guess.final_time_s().clamp(lower, upper),
        };
        let scale_time = (guess.final_time_s() - t0) / (tf - t0);
        let at = |s: f64| guess.at(t0 + s * (tf - t0) * scale_time);
        for k in 0..=self.n_seg {
            let (mut x, _) = at(self.mesh.breaks[k]);
            let bc = if k == 0 {
                Some(&self.spec.initial)
            } else if k == self.n_seg {
                Some(&self.spec.terminal)
            } else {
                None
            };
            if let Some(bc) = bc {
                for i in 0..NX {
                    if let Boundary::Fixed(v) = bc[i] {
                        x[i] = v;
                    }
                }
            }
            for i in 0..NX {
                z[self.vb(k, i)] = (x[i] - self.cx[i]) / self.sx[i];
            }
        }
        for seg in &self.segs {
            for j in 0..seg.tau.len() {
                let g = seg.first + j;
                let (x, u) = at(seg.s_of(j));
                for i in 0..NX {
                    z[self.vx(g, i)] = (x[i] - self.cx[i]) / self.sx[i];
                }
                for l in 0..NU {
                    z[self.vu(g, l)] = (u[l] - self.cu[l]) / self.su[l];
                }
            }
        }
        let vt = self.vt();
        z[vt] = (tf - self.ct) / self.st;
        z
    }

    fn detect<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        guess: &InitialGuess<NX, NU>,
    ) -> Masks<NX, NU> {
        let mut m = Masks {
            fx: [[false; NX]; NX],
            fu: [[false; NU]; NX],
            ft: [false; NX],
            gx: vec![[false; NX]; self.np],
            gu: vec![[false; NU]; self.np],
            gt: vec![false; self.np],
            rx: [false; NX],
            ru: [false; NU],
            rt: self.has_lagrange || self.nlr > 0,
            mx: [false; NX],
        };
        // Sample points: the guess at a few times, perturbed by a fraction of each scale so
        // that no entry vanishes by accident.
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let t0 = guess.times_s[0];
        let span = guess.final_time_s() - t0;
        for frac in [0.13, 0.41, 0.77, 0.93] {
            let (x0, u0) = guess.at(t0 + frac * span);
            let x: [f64; NX] = std::array::from_fn(|i| x0[i] + 0.05 * self.sx[i] * rnd());
            let u: [f64; NU] = std::array::from_fn(|l| u0[l] + 0.05 * self.su[l] * rnd());
            let t = t0 + frac * span;
            let e = self.eval_node(problem, x, u, t);
            for i in 0..NX {
                mark_nonzero(&mut m.fx[i], &mut m.fu[i], &e.fx[i], &e.fu[i]);
                m.ft[i] |= e.ft[i] != 0.0;
            }
            for p in 0..self.np {
                mark_nonzero(&mut m.gx[p], &mut m.gu[p], &e.gx[p], &e.gu[p]);
                m.gt[p] |= e.gt[p] != 0.0;
            }
            for r in 0..self.nlr {
                mark_nonzero(&mut m.rx, &mut m.ru, &e.rx[r], &e.ru[r]);
            }
            let b = self.eval_boundary_at(problem, x, x, t0 + span);
            for r in 0..self.nmr {
                for l in 0..NX {
                    m.mx[l] |= b.rx[r][l] != 0.0;
                }
            }
        }
        m
    }

    fn eval_node<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        x: [f64; NX],
        u: [f64; NU],
        t: f64,
    ) -> NodeEval<NX, NU> {
        let (np, nlr) = (self.np, self.nlr);
        let mut e = NodeEval {
            x,
            u,
            t,
            f: problem.dynamics(&x, &u, t),
            fx: [[0.0; NX]; NX],
            fu: [[0.0; NU]; NX],
            ft: [0.0; NX],
            g: vec![0.0; np],
            gx: vec![[0.0; NX]; np],
            gu: vec![[0.0; NU]; np],
            gt: vec![0.0; np],
            l: 0.0,
            lx: [0.0; NX],
            lu: [0.0; NU],
            lt: 0.0,
            r: vec![0.0; nlr],
            rx: vec![[0.0; NX]; nlr],
            ru: vec![[0.0; NU]; nlr],
            rt: vec![0.0; nlr],
        };
        let mut gd = vec![Dual64::from(0.0); np];
        let mut rd = vec![Dual64::from(0.0); nlr];
        for c in 0..NX + NU + 1 {
            let xd: [Dual64; NX] =
                std::array::from_fn(|i| Dual64::new(x[i], if c == i { 1.0 } else { 0.0 }));
            let ud: [Dual64; NU] =
                std::array::from_fn(|l| Dual64::new(u[l], if c == NX + l { 1.0 } else { 0.0 }));
            let td = Dual64::new(t, if c == NX + NU { 1.0 } else { 0.0 });
            let fd = problem.dynamics(&xd, &ud, td);
            for (i, v) in fd.iter().enumerate() {
                put_derivative(c, v.eps, &mut e.fx[i], &mut e.fu[i], &mut e.ft[i]);
            }
            if np > 0 {
                problem.path(&xd, &ud, td, &mut gd);
                for p in 0..np {
                    e.g[p] = gd[p].re;
                    put_derivative(c, gd[p].eps, &mut e.gx[p], &mut e.gu[p], &mut e.gt[p]);
                }
            }
            if self.has_lagrange {
                let ld = problem.lagrange(&xd, &ud, td).unwrap_or(Dual64::from(0.0));
                e.l = ld.re;
                put_derivative(c, ld.eps, &mut e.lx, &mut e.lu, &mut e.lt);
            }
            if nlr > 0 {
                problem.lagrange_residuals(&xd, &ud, td, &mut rd);
                for r in 0..nlr {
                    e.r[r] = rd[r].re;
                    put_derivative(c, rd[r].eps, &mut e.rx[r], &mut e.ru[r], &mut e.rt[r]);
                }
            }
        }
        e
    }

    fn eval_nodes<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        z: &[f64],
    ) -> Vec<NodeEval<NX, NU>> {
        let t0 = self.spec.t0_s;
        let span = self.tf_of(z) - t0;
        let mut out = Vec::with_capacity(self.n_nodes);
        for seg in &self.segs {
            for j in 0..seg.tau.len() {
                let g = seg.first + j;
                out.push(self.eval_node(
                    problem,
                    self.x_of(z, g),
                    self.u_of(z, g),
                    t0 + seg.s_of(j) * span,
                ));
            }
        }
        out
    }

    fn eval_boundary_at<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        x0: [f64; NX],
        xf: [f64; NX],
        tf: f64,
    ) -> BoundaryEval<NX> {
        let nmr = self.nmr;
        let mut b = BoundaryEval {
            phi: 0.0,
            phi_x0: [0.0; NX],
            phi_xf: [0.0; NX],
            phi_tf: 0.0,
            r: vec![0.0; nmr],
            rx: vec![[0.0; NX]; nmr],
            rt: vec![0.0; nmr],
        };
        if self.has_mayer {
            for c in 0..2 * NX + 1 {
                let x0d: [Dual64; NX] =
                    std::array::from_fn(|i| Dual64::new(x0[i], if c == i { 1.0 } else { 0.0 }));
                let xfd: [Dual64; NX] = std::array::from_fn(|i| {
                    Dual64::new(xf[i], if c == NX + i { 1.0 } else { 0.0 })
                });
                let td = Dual64::new(tf, if c == 2 * NX { 1.0 } else { 0.0 });
                let v = problem.mayer(&x0d, &xfd, td).unwrap_or(Dual64::from(0.0));
                b.phi = v.re;
                if c < NX {
                    b.phi_x0[c] = v.eps;
                } else if c < 2 * NX {
                    b.phi_xf[c - NX] = v.eps;
                } else {
                    b.phi_tf = v.eps;
                }
            }
        }
        if nmr > 0 {
            let mut rd = vec![Dual64::from(0.0); nmr];
            for c in 0..NX + 1 {
                let xfd: [Dual64; NX] =
                    std::array::from_fn(|i| Dual64::new(xf[i], if c == i { 1.0 } else { 0.0 }));
                let td = Dual64::new(tf, if c == NX { 1.0 } else { 0.0 });
                problem.mayer_residuals(&xfd, td, &mut rd);
                for r in 0..nmr {
                    b.r[r] = rd[r].re;
                    if c < NX {
                        b.rx[r][c] = rd[r].eps;
                    } else {
                        b.rt[r] = rd[r].eps;
                    }
                }
            }
        }
        b
    }

    fn eval_boundary<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        z: &[f64],
    ) -> BoundaryEval<NX> {
        self.eval_boundary_at(
            problem,
            self.b_of(z, 0),
            self.b_of(z, self.n_seg),
            self.tf_of(z),
        )
    }

    /// Merit: scaled cost plus the ℓ1 penalties of dynamics defects and path violations
    /// (`viol_sum` is the weighted penalty of [`Self::path_violation`]).
    fn merit(
        &self,
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        b: &BoundaryEval<NX>,
        defect_sum: f64,
        viol_sum: f64,
    ) -> f64 {
        self.cost(z, nodes, b) / self.spec.cost_scale + defect_sum + viol_sum
    }

    /// Largest absolute scaled defect at z, and the defects' ℓ1 penalty: each collocation row
    /// weighted by its own penalty, the (linear) end-point rows by the virtual-control weight.
    fn defects(&self, z: &[f64], nodes: &[NodeEval<NX, NU>]) -> (f64, f64) {
        let d = self.defect_rows(z, nodes);
        let worst = d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let w = self.settings.virtual_control_weight;
        let pen: f64 = d
            .iter()
            .enumerate()
            .map(|(r, v)| v.abs() * self.row_penalty.get(r).copied().unwrap_or(w))
            .sum();
        if pen.is_finite() {
            (worst, pen)
        } else {
            (f64::INFINITY, f64::INFINITY)
        }
    }

    /// Scaled dynamics defects in constraint-row order (collocation rows, then quadrature).
    fn defect_rows(&self, z: &[f64], nodes: &[NodeEval<NX, NU>]) -> Vec<f64> {
        let span = self.tf_of(z) - self.spec.t0_s;
        let mut out = vec![0.0; self.n_dyn];
        for (k, seg) in self.segs.iter().enumerate() {
            let n = seg.tau.len();
            for i in 0..NX {
                let mut quad = 0.0;
                for j in 0..n {
                    let g = seg.first + j;
                    let mut dx = seg.d[j][0] * z[self.vb(k, i)];
                    for m in 1..=n {
                        dx += seg.d[j][m] * z[self.vx(seg.first + m - 1, i)];
                    }
                    let rhs = seg.half * span * nodes[g].f[i] / self.sx[i];
                    out[g * NX + i] = dx - rhs;
                    quad += seg.w[j] * dx;
                }
                out[self.n_nodes * NX + k * NX + i] =
                    z[self.vb(k + 1, i)] - z[self.vb(k, i)] - quad;
            }
        }
        out
    }

    /// Largest path-constraint violation outside the recovery window
    /// ([`ProblemSpec::path_recovery_s`]) and the weighted ℓ1 penalty of all violations: the
    /// slack weight outside the window, the recovery weight within it.
    fn path_violation<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        nodes: &[NodeEval<NX, NU>],
    ) -> (f64, f64) {
        let mut worst: f64 = 0.0;
        let mut sum = 0.0;
        for n in nodes {
            let elastic = self.elastic(n.t);
            let w = self.slack_weight_at(n.t);
            for p in 0..self.np {
                let v = violation(problem, n, p);
                if !elastic {
                    worst = worst.max(v);
                }
                sum += w * v;
            }
        }
        if sum.is_finite() {
            (worst, sum)
        } else {
            (f64::INFINITY, f64::INFINITY)
        }
    }

    /// The recovery window's share of the path penalty: part of the objective there.
    fn recovery_penalty<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        nodes: &[NodeEval<NX, NU>],
    ) -> f64 {
        let mut sum = 0.0;
        for n in nodes.iter().filter(|n| self.elastic(n.t)) {
            sum += (0..self.np).map(|p| violation(problem, n, p)).sum::<f64>();
        }
        self.settings.recovery_weight * sum
    }

    /// Penalty weight of a path violation at time `t`.
    fn slack_weight_at(&self, t: f64) -> f64 {
        if self.elastic(t) {
            self.settings.recovery_weight
        } else {
            self.settings.slack_weight
        }
    }

    /// True at times within the path constraints' recovery window.
    fn elastic(&self, t: f64) -> bool {
        t - self.spec.t0_s < self.spec.path_recovery_s
    }

    /// The Mayer cost plus the Gauss quadrature of `integrand` over the nodes.
    fn with_quadrature(
        &self,
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        b: &BoundaryEval<NX>,
        integrand: impl Fn(&NodeEval<NX, NU>) -> f64,
    ) -> f64 {
        let span = self.tf_of(z) - self.spec.t0_s;
        let mut j = b.phi + 0.5 * b.r.iter().map(|r| r * r).sum::<f64>();
        for seg in &self.segs {
            for jj in 0..seg.tau.len() {
                let w = seg.half * span * seg.w[jj];
                j += w * integrand(&nodes[seg.first + jj]);
            }
        }
        j
    }

    /// The cost without its Lagrange residuals (see `ScpSettings::regularization_residuals`).
    fn primary_cost(&self, z: &[f64], nodes: &[NodeEval<NX, NU>], b: &BoundaryEval<NX>) -> f64 {
        self.with_quadrature(z, nodes, b, |n| n.l)
    }

    fn cost(&self, z: &[f64], nodes: &[NodeEval<NX, NU>], b: &BoundaryEval<NX>) -> f64 {
        self.with_quadrature(z, nodes, b, |n| {
            n.l + 0.5 * n.r.iter().map(|r| r * r).sum::<f64>()
        })
    }

    /// Assemble A and b (and count rows) at iterate z̄ into `sink`.
    fn assemble_a<S: Sink>(
        &self,
        problem_bounds: &[(f64, f64)],
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        sink: &mut S,
        b: &mut Vec<f64>,
        path_rows: &mut Vec<(Option<usize>, Option<usize>)>,
    ) -> usize {
        let m = self.masks.as_ref().expect("masks detected");
        path_rows.clear();
        let span = self.tf_of(z) - self.spec.t0_s;
        let vt = self.vt();
        let zt = z[vt];
        b.clear();
        // Collocation rows.
        for (k, seg) in self.segs.iter().enumerate() {
            let n = seg.tau.len();
            for j in 0..n {
                let g = seg.first + j;
                let e = &nodes[g];
                let sj = seg.s_of(j);
                for i in 0..NX {
                    let row = g * NX + i;
                    let c = seg.half / self.sx[i];
                    sink.put(row, self.vb(k, i), seg.d[j][0]);
                    for mm in 1..=n {
                        sink.put(row, self.vx(seg.first + mm - 1, i), seg.d[j][mm]);
                    }
                    let mut rhs = c * span * e.f[i];
                    for l in 0..NX {
                        if m.fx[i][l] {
                            let a = c * span * e.fx[i][l] * self.sx[l];
                            sink.put(row, self.vx(g, l), -a);
                            rhs -= a * z[self.vx(g, l)];
                        }
                    }
                    for l in 0..NU {
                        if m.fu[i][l] {
                            let a = c * span * e.fu[i][l] * self.su[l];
                            sink.put(row, self.vu(g, l), -a);
                            rhs -= a * z[self.vu(g, l)];
                        }
                    }
                    let at = c * (e.f[i] + span * e.ft[i] * sj) * self.st;
                    sink.put(row, vt, -at);
                    rhs -= at * zt;
                    sink.put(row, self.vnu_plus(row), -1.0);
                    sink.put(row, self.vnu_minus(row), 1.0);
                    b.push(rhs);
                }
            }
        }
        // End-point rows: X_end = X_start + Σ_j w_j (D X)_j, the Gauss quadrature of the
        // collocated derivative. Equal to the GPM's X_end = X_start + (Δs/2)·T·Σ w_j f_j
        // wherever the collocation rows hold, but linear and local to the state values, so it
        // needs no Jacobians and no virtual control.
        for (k, seg) in self.segs.iter().enumerate() {
            let n = seg.tau.len();
            for i in 0..NX {
                let row = self.n_nodes * NX + k * NX + i;
                sink.put(row, self.vb(k + 1, i), 1.0);
                for m in 0..=n {
                    let c: f64 = (0..n).map(|j| seg.w[j] * seg.d[j][m]).sum();
                    if m == 0 {
                        sink.put(row, self.vb(k, i), -1.0 - c);
                    } else {
                        sink.put(row, self.vx(seg.first + m - 1, i), -c);
                    }
                }
                b.push(0.0);
            }
        }
        // Fixed boundary conditions and fixed final time.
        let mut row = self.n_dyn;
        for (k, bc) in [(0, &self.spec.initial), (self.n_seg, &self.spec.terminal)] {
            for i in 0..NX {
                if let Boundary::Fixed(v) = bc[i] {
                    sink.put(row, self.vb(k, i), 1.0);
                    b.push((v - self.cx[i]) / self.sx[i]);
                    row += 1;
                }
            }
        }
        if let FinalTime::Fixed(tf) = self.spec.final_time {
            sink.put(row, vt, 1.0);
            b.push((tf - self.ct) / self.st);
            row += 1;
        }
        debug_assert_eq!(row, b.len());
        // Inequalities (A z ≤ b): bounds.
        let bound =
            |sink: &mut S, b: &mut Vec<f64>, row: &mut usize, var: usize, lo: f64, hi: f64| {
                if hi.is_finite() {
                    sink.put(*row, var, 1.0);
                    b.push(hi);
                    *row += 1;
                }
                if lo.is_finite() {
                    sink.put(*row, var, -1.0);
                    b.push(-lo);
                    *row += 1;
                }
            };
        let sb = &self.spec.state_bounds;
        for k in 0..=self.n_seg {
            let bc = if k == 0 {
                Some(&self.spec.initial)
            } else if k == self.n_seg {
                Some(&self.spec.terminal)
            } else {
                None
            };
            for i in 0..NX {
                let (mut lo, mut hi) = (sb.lower[i], sb.upper[i]);
                match bc.map(|bc| bc[i]) {
                    Some(Boundary::Fixed(_)) => continue,
                    Some(Boundary::Bounded { lower, upper }) => {
                        lo = lo.max(lower);
                        hi = hi.min(upper);
                    }
                    _ => {}
                }
                let (s, c) = (self.sx[i], self.cx[i]);
                bound(sink, b, &mut row, self.vb(k, i), (lo - c) / s, (hi - c) / s);
            }
        }
        for g in 0..self.n_nodes {
            for i in 0..NX {
                let (s, c) = (self.sx[i], self.cx[i]);
                bound(
                    sink,
                    b,
                    &mut row,
                    self.vx(g, i),
                    (sb.lower[i] - c) / s,
                    (sb.upper[i] - c) / s,
                );
            }
            for l in 0..NU {
                let cb = &self.spec.control_bounds;
                let (s, c) = (self.su[l], self.cu[l]);
                bound(
                    sink,
                    b,
                    &mut row,
                    self.vu(g, l),
                    (cb.lower[l] - c) / s,
                    (cb.upper[l] - c) / s,
                );
            }
        }
        if let FinalTime::Free { lower, upper } = self.spec.final_time {
            bound(
                sink,
                b,
                &mut row,
                vt,
                (lower - self.ct) / self.st,
                (upper - self.ct) / self.st,
            );
        }
        // Linearized path constraints with slack.
        for (g, e) in nodes.iter().enumerate() {
            for p in 0..self.np {
                let (lo, hi) = problem_bounds[p];
                let mut lin = e.g[p];
                let mut coeffs: Vec<(usize, f64)> = Vec::with_capacity(NX + NU + 1);
                for l in 0..NX {
                    if m.gx[p][l] {
                        let a = e.gx[p][l] * self.sx[l];
                        coeffs.push((self.vx(g, l), a));
                        lin -= a * z[self.vx(g, l)];
                    }
                }
                for l in 0..NU {
                    if m.gu[p][l] {
                        let a = e.gu[p][l] * self.su[l];
                        coeffs.push((self.vu(g, l), a));
                        lin -= a * z[self.vu(g, l)];
                    }
                }
                if m.gt[p] {
                    let seg = self.segs.iter().rposition(|s| s.first <= g).unwrap_or(0);
                    let sj = self.segs[seg].s_of(g - self.segs[seg].first);
                    let a = e.gt[p] * sj * self.st;
                    coeffs.push((vt, a));
                    lin -= a * zt;
                }
                let slack = self.vslack(g, p);
                let mut rows = (None, None);
                if hi.is_finite() {
                    for &(v, a) in &coeffs {
                        sink.put(row, v, a);
                    }
                    sink.put(row, slack, -1.0);
                    b.push(hi - lin);
                    rows.0 = Some(row);
                    row += 1;
                }
                if lo.is_finite() {
                    for &(v, a) in &coeffs {
                        sink.put(row, v, -a);
                    }
                    sink.put(row, slack, -1.0);
                    b.push(lin - lo);
                    rows.1 = Some(row);
                    row += 1;
                }
                path_rows.push(rows);
            }
        }
        // Nonnegativity of virtual controls and slacks.
        for v in self.n_core..self.n_var {
            sink.put(row, v, -1.0);
            b.push(0.0);
            row += 1;
        }
        row
    }

    /// Assemble the upper triangle of P and the vector q at z̄.
    fn assemble_p<P: OptimalControlProblem<NX, NU>, S: Sink>(
        &self,
        problem: &P,
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        bnd: &BoundaryEval<NX>,
        sink: &mut S,
        q: &mut Vec<f64>,
    ) {
        let m = self.masks.as_ref().expect("masks detected");
        let w_tr = self.trust_weight;
        let wc = 1.0 / self.spec.cost_scale;
        let span = self.tf_of(z) - self.spec.t0_s;
        let vt = self.vt();
        q.clear();
        q.resize(self.n_var, 0.0);
        for v in 0..self.n_core {
            sink.put(v, v, 2.0 * w_tr);
            q[v] = -2.0 * w_tr * z[v];
        }
        for r in 0..2 * self.n_vc {
            q[self.n_core + r] = self.row_penalty[r % self.n_vc];
        }
        for (g, n) in nodes.iter().enumerate() {
            let w = self.slack_weight_at(n.t);
            for p in 0..self.np {
                q[self.vslack(g, p)] = w;
            }
        }
        // Mayer: linear part and Gauss–Newton on residuals.
        if self.has_mayer {
            for i in 0..NX {
                q[self.vb(0, i)] += wc * bnd.phi_x0[i] * self.sx[i];
                q[self.vb(self.n_seg, i)] += wc * bnd.phi_xf[i] * self.sx[i];
            }
            q[vt] += wc * bnd.phi_tf * self.st;
        }
        if self.nmr > 0 {
            let mut vars: Vec<usize> = (0..NX)
                .filter(|&i| m.mx[i])
                .map(|i| self.vb(self.n_seg, i))
                .collect();
            vars.push(vt);
            let jac = |r: usize, v: usize| -> f64 {
                if v == vt {
                    bnd.rt[r] * self.st
                } else {
                    let i = v - self.vb(self.n_seg, 0);
                    bnd.rx[r][i] * self.sx[i]
                }
            };
            self.gauss_newton(&vars, self.nmr, &|r| bnd.r[r], &jac, z, wc, sink, q);
        }
        // Lagrange terms and Lagrangian Hessians at every node.
        for seg in &self.segs {
            for j in 0..seg.tau.len() {
                let g = seg.first + j;
                let e = &nodes[g];
                let sj = seg.s_of(j);
                let w = seg.half * seg.w[j];
                if self.has_lagrange {
                    for l in 0..NX {
                        q[self.vx(g, l)] += wc * w * span * e.lx[l] * self.sx[l];
                    }
                    for l in 0..NU {
                        q[self.vu(g, l)] += wc * w * span * e.lu[l] * self.su[l];
                    }
                    q[vt] += wc * w * (e.l + span * e.lt * sj) * self.st;
                }
                if self.nlr > 0 {
                    let mut vars: Vec<usize> = (0..NX)
                        .filter(|&i| m.rx[i])
                        .map(|i| self.vx(g, i))
                        .collect();
                    vars.extend((0..NU).filter(|&l| m.ru[l]).map(|l| self.vu(g, l)));
                    if m.rt {
                        vars.push(vt);
                    }
                    // ρ̂ = √(w T) ρ(x, u, t_j) with t_j = t0 + s_j T.
                    let sq = (w * span).sqrt();
                    let jac = |r: usize, v: usize| -> f64 {
                        if v == vt {
                            (0.5 * (w / span).sqrt() * e.r[r] + sq * e.rt[r] * sj) * self.st
                        } else if v >= self.vu(g, 0) && v < self.vu(g, 0) + NU {
                            let l = v - self.vu(g, 0);
                            sq * e.ru[r][l] * self.su[l]
                        } else {
                            let i = v - self.vx(g, 0);
                            sq * e.rx[r][i] * self.sx[i]
                        }
                    };
                    self.gauss_newton(&vars, self.nlr, &|r| sq * e.r[r], &jac, z, wc, sink, q);
                }
                if !self.hess_vars.is_empty() {
                    let h = match &self.duals {
                        Some(y) => {
                            let mu: [f64; NX] =
                                std::array::from_fn(|i| -(seg.half / self.sx[i]) * y[g * NX + i]);
                            let nu: Vec<f64> = (0..self.np)
                                .map(|p| {
                                    let (up, lo) = self.path_rows[g * self.np + p];
                                    up.map_or(0.0, |r| y[r]) - lo.map_or(0.0, |r| y[r])
                                })
                                .collect();
                            let lag_w = if self.has_lagrange {
                                wc * w * span
                            } else {
                                0.0
                            };
                            self.node_hessian(problem, e, span, &mu, &nu, lag_w)
                        }
                        None => vec![0.0; self.hess_vars.len().pow(2)],
                    };
                    let nh = self.hess_vars.len();
                    let var = |a: usize| {
                        let v = self.hess_vars[a];
                        if v < NX {
                            self.vx(g, v)
                        } else {
                            self.vu(g, v - NX)
                        }
                    };
                    // ½(z − z̄)ᵀH(z − z̄): H into P, −H z̄ into q.
                    for a in 0..nh {
                        for bb in a..nh {
                            sink.put(var(a), var(bb), h[a * nh + bb]);
                        }
                        let hz: f64 = (0..nh).map(|bb| h[a * nh + bb] * z[var(bb)]).sum();
                        q[var(a)] -= hz;
                    }
                }
            }
        }
    }

    /// Active variables of the node Hessians, from second derivatives at sample points.
    fn detect_hessian<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        guess: &InitialGuess<NX, NU>,
    ) -> Vec<usize> {
        let all: Vec<usize> = (0..NX + NU).collect();
        let mut active = vec![false; NX + NU];
        let t0 = guess.times_s[0];
        let span = guess.final_time_s() - t0;
        for frac in [0.21, 0.58, 0.87] {
            let (x0, u0) = guess.at(t0 + frac * span);
            let x: [f64; NX] =
                std::array::from_fn(|i| x0[i] + 0.01 * self.sx[i] * (0.3 + 0.1 * i as f64));
            let u: [f64; NU] =
                std::array::from_fn(|l| u0[l] + 0.01 * self.su[l] * (0.2 + 0.1 * l as f64));
            let e = self.eval_node(problem, x, u, t0 + frac * span);
            let mu = [1.0; NX];
            let nu = vec![1.0; self.np];
            let h = self.raw_hessian(problem, &e, 1.0, &mu, &nu, 1.0, &all);
            let n = all.len();
            for a in 0..n {
                for b in 0..n {
                    if h[a * n + b] != 0.0 {
                        active[a] = true;
                        active[b] = true;
                    }
                }
            }
        }
        (0..NX + NU).filter(|&v| active[v]).collect()
    }

    /// Hessian over `vars` (scaled variables) of
    /// h = span·Σ μ_i f_i + Σ ν_p g_p + lag_w·ℓ at the node, dense row-major.
    #[allow(clippy::too_many_arguments)]
    fn raw_hessian<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        e: &NodeEval<NX, NU>,
        span: f64,
        mu: &[f64; NX],
        nu: &[f64],
        lag_w: f64,
        vars: &[usize],
    ) -> Vec<f64> {
        use num_dual::HyperDual64;
        let n = vars.len();
        let mut h = vec![0.0; n * n];
        let mut gd = vec![HyperDual64::from(0.0); self.np];
        let scale = |v: usize| if v < NX { self.sx[v] } else { self.su[v - NX] };
        for a in 0..n {
            for b in a..n {
                let (va, vb) = (vars[a], vars[b]);
                let seed = |v: usize, val: f64| {
                    HyperDual64::new(
                        val,
                        if v == va { 1.0 } else { 0.0 },
                        if v == vb { 1.0 } else { 0.0 },
                        0.0,
                    )
                };
                let xd: [HyperDual64; NX] = std::array::from_fn(|i| seed(i, e.x[i]));
                let ud: [HyperDual64; NU] = std::array::from_fn(|l| seed(NX + l, e.u[l]));
                let td = HyperDual64::from(e.t);
                let f = problem.dynamics(&xd, &ud, td);
                let mut v = 0.0;
                for i in 0..NX {
                    v += span * mu[i] * f[i].eps1eps2;
                }
                if self.np > 0 {
                    problem.path(&xd, &ud, td, &mut gd);
                    for p in 0..self.np {
                        v += nu[p] * gd[p].eps1eps2;
                    }
                }
                if lag_w != 0.0
                    && let Some(l) = problem.lagrange(&xd, &ud, td)
                {
                    v += lag_w * l.eps1eps2;
                }
                let v = v * scale(va) * scale(vb);
                h[a * n + b] = v;
                h[b * n + a] = v;
            }
        }
        h
    }

    /// The node's Lagrangian Hessian over the active variables, projected on the PSD cone.
    fn node_hessian<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        e: &NodeEval<NX, NU>,
        span: f64,
        mu: &[f64; NX],
        nu: &[f64],
        lag_w: f64,
    ) -> Vec<f64> {
        let n = self.hess_vars.len();
        let h = self.raw_hessian(problem, e, span, mu, nu, lag_w, &self.hess_vars);
        let m = nalgebra::DMatrix::from_row_slice(n, n, &h);
        let eig = m.symmetric_eigen();
        let lam = eig.eigenvalues.map(|l| l.max(0.0));
        let p = &eig.eigenvectors
            * nalgebra::DMatrix::from_diagonal(&lam)
            * eig.eigenvectors.transpose();
        let mut out = vec![0.0; n * n];
        for a in 0..n {
            for b in 0..n {
                out[a * n + b] = 0.5 * (p[(a, b)] + p[(b, a)]);
            }
        }
        out
    }

    /// Add wc·½‖ρ + J(z − z̄)‖² over variables `vars` to P (upper triangle) and q.
    #[allow(clippy::too_many_arguments)]
    fn gauss_newton<S: Sink>(
        &self,
        vars: &[usize],
        n_res: usize,
        res: &dyn Fn(usize) -> f64,
        jac: &dyn Fn(usize, usize) -> f64,
        z: &[f64],
        wc: f64,
        sink: &mut S,
        q: &mut [f64],
    ) {
        let nv = vars.len();
        let mut jm = vec![0.0; n_res * nv];
        for r in 0..n_res {
            for (a, &v) in vars.iter().enumerate() {
                jm[r * nv + a] = jac(r, v);
            }
        }
        for a in 0..nv {
            for bb in 0..nv {
                let (va, vb) = (vars[a], vars[bb]);
                if va > vb {
                    continue;
                }
                let mut s = 0.0;
                for r in 0..n_res {
                    s += jm[r * nv + a] * jm[r * nv + bb];
                }
                sink.put(va, vb, wc * s);
            }
        }
        // q += Jᵀ(ρ − J z̄)
        for r in 0..n_res {
            let mut jz = 0.0;
            for (a, &v) in vars.iter().enumerate() {
                jz += jm[r * nv + a] * z[v];
            }
            let c = res(r) - jz;
            for (a, &v) in vars.iter().enumerate() {
                q[v] += wc * jm[r * nv + a] * c;
            }
        }
    }

    /// Assemble the subproblem at z̄ in deviation form (variables δ = z − z̄_ext, with z̄_ext the
    /// iterate with virtual controls and slacks at zero) and hand it to Clarabel. Deviation
    /// form keeps the large constant −w_tr‖z̄‖² out of the objective, whose relative accuracy
    /// would otherwise swamp the predicted reductions of late iterations.
    fn update_qp<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        bnd: &BoundaryEval<NX>,
    ) -> Result<(), GpmError> {
        let bounds: Vec<(f64, f64)> = (0..self.np).map(|p| problem.path_bounds(p)).collect();
        let mut b = Vec::new();
        let mut q = Vec::new();
        let mut qp = match self.qp.take() {
            Some(qp) => qp,
            None => {
                let mut pa = Pattern::default();
                let mut path_rows = Vec::new();
                let rows = self.assemble_a(&bounds, z, nodes, &mut pa, &mut b, &mut path_rows);
                self.path_rows = path_rows;
                self.n_eq = self.n_dyn
                    + self
                        .spec
                        .initial
                        .iter()
                        .filter(|b| matches!(b, Boundary::Fixed(_)))
                        .count()
                    + self
                        .spec
                        .terminal
                        .iter()
                        .filter(|b| matches!(b, Boundary::Fixed(_)))
                        .count()
                    + usize::from(matches!(self.spec.final_time, FinalTime::Fixed(_)));
                self.n_ineq = rows - self.n_eq;
                let (a_csc, a_map) = pa.compress(rows, self.n_var);
                let mut pp = Pattern::default();
                self.assemble_p(problem, z, nodes, bnd, &mut pp, &mut q);
                let (p_csc, p_map) = pp.compress(self.n_var, self.n_var);
                if std::env::var_os("REENTRY_GPM_DEBUG").is_some() {
                    eprintln!(
                        "QP: {} variables, {} rows ({} equalities), A nnz {}, P nnz {}",
                        self.n_var,
                        rows,
                        self.n_eq,
                        a_csc.rowval.len(),
                        p_csc.rowval.len()
                    );
                }
                Qp {
                    solver: None,
                    a: Values::new(a_map, a_csc.nzval.len()),
                    p: Values::new(p_map, p_csc.nzval.len()),
                    a_csc,
                    p_csc,
                    q: Vec::new(),
                    b: Vec::new(),
                }
            }
        };
        let mut fill = Fill {
            slot: &mut qp.a.slot,
            next: 0,
        };
        let mut path_rows = Vec::new();
        self.assemble_a(&bounds, z, nodes, &mut fill, &mut b, &mut path_rows);
        qp.a.scatter();
        let mut fill = Fill {
            slot: &mut qp.p.slot,
            next: 0,
        };
        self.assemble_p(problem, z, nodes, bnd, &mut fill, &mut q);
        qp.p.scatter();
        // Deviation form: b ← b − A z̄_ext, q ← q + P z̄_ext.
        let mut zx = z.to_vec();
        zx[self.n_core..].iter_mut().for_each(|v| *v = 0.0);
        let a = &qp.a_csc;
        for c in 0..a.n {
            if zx[c] != 0.0 {
                for k in a.colptr[c]..a.colptr[c + 1] {
                    b[a.rowval[k]] -= qp.a.nz[k] * zx[c];
                }
            }
        }
        let p = &qp.p_csc;
        for c in 0..p.n {
            for k in p.colptr[c]..p.colptr[c + 1] {
                let r = p.rowval[k];
                let v = qp.p.nz[k];
                q[r] += v * zx[c];
                if r != c {
                    q[c] += v * zx[r];
                }
            }
        }
        match qp.solver.as_mut() {
            None => {
                let a_mat = with_values(&qp.a_csc, &qp.a.nz);
                let p_mat = with_values(&qp.p_csc, &qp.p.nz);
                let cones = [
                    SupportedConeT::ZeroConeT(self.n_eq),
                    SupportedConeT::NonnegativeConeT(self.n_ineq),
                ];
                let settings = DefaultSettings {
                    verbose: false,
                    presolve_enable: false,
                    input_sparse_dropzeros: false,
                    max_iter: self.settings.qp_max_iterations,
                    tol_gap_abs: self.settings.qp_tolerance,
                    tol_gap_rel: self.settings.qp_tolerance,
                    tol_feas: self.settings.qp_tolerance,
                    tol_ktratio: self.settings.qp_tolerance.sqrt().min(1e-6),
                    iterative_refinement_reltol: self.settings.qp_refinement_tolerance,
                    iterative_refinement_abstol: self.settings.qp_refinement_tolerance,
                    ..DefaultSettings::default()
                };
                let solver = DefaultSolver::new(&p_mat, &q, &a_mat, &b, &cones, settings)
                    .map_err(|e| GpmError::Solver(format!("{e:?}")))?;
                qp.solver = Some(solver);
            }
            Some(solver) => {
                let upd = |r: Result<
                    (),
                    clarabel::solver::implementations::default::DataUpdateError,
                >| { r.map_err(|e| GpmError::Solver(format!("{e:?}"))) };
                upd(solver.update_A(&qp.a.nz))?;
                upd(solver.update_P(&qp.p.nz))?;
                upd(solver.update_q(&q))?;
                upd(solver.update_b(&b))?;
            }
        }
        qp.q = q;
        qp.b = b;
        self.qp = Some(qp);
        Ok(())
    }

    /// Re-solve the last subproblem with its constraints shifted by the second-order
    /// residuals at the trial point z̄ + δ; returns the corrected trial point.
    fn second_order_correction(
        &mut self,
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        delta: &[f64],
        z_trial: &[f64],
        nodes_trial: &[NodeEval<NX, NU>],
    ) -> Result<Option<Vec<f64>>, GpmError> {
        let d0 = self.defect_rows(z, nodes);
        let d1 = self.defect_rows(z_trial, nodes_trial);
        let mut qp = self.qp.take().expect("built");
        // A·δ over the core variables only (virtual controls and slacks excluded).
        let a = &qp.a_csc;
        let mut ad = vec![0.0; a.m];
        for c in 0..self.n_core {
            if delta[c] != 0.0 {
                for k in a.colptr[c]..a.colptr[c + 1] {
                    ad[a.rowval[k]] += qp.a.nz[k] * delta[c];
                }
            }
        }
        let mut b = qp.b.clone();
        for r in 0..self.n_dyn {
            b[r] -= d1[r] - d0[r] - ad[r];
        }
        for g in 0..self.n_nodes {
            for p in 0..self.np {
                let (up, lo) = self.path_rows[g * self.np + p];
                let lin = match (up, lo) {
                    (Some(r), _) => ad[r],
                    (None, Some(r)) => -ad[r],
                    (None, None) => continue,
                };
                let r2 = nodes_trial[g].g[p] - nodes[g].g[p] - lin;
                if let Some(r) = up {
                    b[r] -= r2;
                }
                if let Some(r) = lo {
                    b[r] += r2;
                }
            }
        }
        let solver = qp.solver.as_mut().expect("built");
        let res = solver
            .update_b(&b)
            .map_err(|e| GpmError::Solver(format!("{e:?}")));
        let out = match res {
            Ok(()) => {
                solver.solve();
                if matches!(
                    solver.solution.status,
                    SolverStatus::Solved | SolverStatus::AlmostSolved
                ) {
                    let x = &solver.solution.x;
                    Some(
                        (0..self.n_var)
                            .map(|i| if i < self.n_core { z[i] + x[i] } else { x[i] })
                            .collect(),
                    )
                } else {
                    None
                }
            }
            Err(e) => {
                self.qp = Some(qp);
                return Err(e);
            }
        };
        self.qp = Some(qp);
        Ok(out)
    }
}

/// Mark the entries of a (∂/∂x, ∂/∂u) row that are nonzero.
/// How far path constraint `p` is outside its bounds at node `n` (0 within them).
fn violation<P: OptimalControlProblem<NX, NU>, const NX: usize, const NU: usize>(
    problem: &P,
    n: &NodeEval<NX, NU>,
    p: usize,
) -> f64 {
    let (lo, hi) = problem.path_bounds(p);
    (n.g[p] - hi).max(lo - n.g[p]).max(0.0)
}

fn mark_nonzero<const NX: usize, const NU: usize>(
    mx: &mut [bool; NX],
    mu: &mut [bool; NU],
    dx: &[f64; NX],
    du: &[f64; NU],
) {
    for l in 0..NX {
        mx[l] |= dx[l] != 0.0;
    }
    for l in 0..NU {
        mu[l] |= du[l] != 0.0;
    }
}

/// Store the derivative along seed direction `c` of the stacked (x, u, t) into its part.
fn put_derivative<const NX: usize, const NU: usize>(
    c: usize,
    d: f64,
    dx: &mut [f64; NX],
    du: &mut [f64; NU],
    dt: &mut f64,
) {
    if c < NX {
        dx[c] = d;
    } else if c < NX + NU {
        du[c - NX] = d;
    } else {
        *dt = d;
    }
}

fn with_values(m: &CscMatrix<f64>, v: &[f64]) -> CscMatrix<f64> {
    CscMatrix::new(m.m, m.n, m.colptr.clone(), m.rowval.clone(), v.to_vec())
}

/// Both bounds finite and apart: the half range scales the component.
fn bounded(lo: f64, hi: f64) -> bool {
    lo.is_finite() && hi.is_finite() && hi > lo
}

/// Scale and centre of a component without bounds, from its guess values: the half range,
/// or the magnitude where the guess is constant, or 1 where it is zero throughout.
fn guess_scale(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (1.0, 0.0);
    }
    let half = 0.5 * (hi - lo);
    let mag = lo.abs().max(hi.abs());
    let s = if half > 1e-6 * mag {
        half
    } else if mag > 0.0 {
        mag
    } else {
        1.0
    };
    (s, 0.5 * (hi + lo))
}

fn scales<const N: usize>(
    lo: &[f64; N],
    hi: &[f64; N],
    over: Option<[f64; N]>,
) -> ([f64; N], [f64; N]) {
    let mut s = [1.0; N];
    let mut c = [0.0; N];
    for i in 0..N {
        if bounded(lo[i], hi[i]) {
            s[i] = 0.5 * (hi[i] - lo[i]);
            c[i] = 0.5 * (hi[i] + lo[i]);
        }
        if let Some(o) = over {
            s[i] = o[i];
        }
    }
    (s, c)
}

/// True unless lo < hi (NaN bounds make a range empty).
fn empty_range(lo: f64, hi: f64) -> bool {
    lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less)
}

fn check_spec<const NX: usize, const NU: usize>(
    spec: &ProblemSpec<NX, NU>,
) -> Result<(), GpmError> {
    let bad = |m: String| Err(GpmError::Spec(m));
    if !spec.t0_s.is_finite() {
        return bad("t0 must be finite".into());
    }
    match spec.final_time {
        FinalTime::Fixed(tf) if !(tf > spec.t0_s && tf.is_finite()) => {
            return bad(format!(
                "fixed final time {tf} must exceed t0 {}",
                spec.t0_s
            ));
        }
        FinalTime::Free { lower, upper }
            if !(lower > spec.t0_s && upper > lower && upper.is_finite()) =>
        {
            return bad(format!(
                "final-time bounds [{lower}, {upper}] must satisfy t0 < lower < upper < ∞"
            ));
        }
        _ => {}
    }
    for i in 0..NX {
        let (lo, hi) = (spec.state_bounds.lower[i], spec.state_bounds.upper[i]);
        if empty_range(lo, hi) {
            return bad(format!("state {i} bounds [{lo}, {hi}] are empty"));
        }
        for (name, bc) in [("initial", spec.initial[i]), ("terminal", spec.terminal[i])] {
            match bc {
                Boundary::Fixed(v) if !(v >= lo && v <= hi) => {
                    return bad(format!(
                        "{name} value {v} of state {i} lies outside [{lo}, {hi}]"
                    ));
                }
                Boundary::Bounded { lower, upper } if empty_range(lower, upper) => {
                    return bad(format!(
                        "{name} bounds of state {i} [{lower}, {upper}] are empty"
                    ));
                }
                _ => {}
            }
        }
    }
    for l in 0..NU {
        let (lo, hi) = (spec.control_bounds.lower[l], spec.control_bounds.upper[l]);
        if empty_range(lo, hi) {
            return bad(format!("control {l} bounds [{lo}, {hi}] are empty"));
        }
    }
    if !(spec.cost_scale > 0.0 && spec.cost_scale.is_finite()) {
        return bad("cost scale must be positive".into());
    }
    if !(spec.path_recovery_s >= 0.0 && spec.path_recovery_s.is_finite()) {
        return bad("the path recovery window must be finite and ≥ 0".into());
    }
    Ok(())
}

fn same_structure<const NX: usize, const NU: usize>(
    a: &ProblemSpec<NX, NU>,
    b: &ProblemSpec<NX, NU>,
) -> bool {
    let kind = |x: &Boundary| match x {
        Boundary::Free => 0,
        Boundary::Fixed(_) => 1,
        Boundary::Bounded { .. } => 2,
    };
    let fin = |v: &[f64]| v.iter().map(|x| x.is_finite()).collect::<Vec<_>>();
    a.initial.iter().map(kind).eq(b.initial.iter().map(kind))
        && a.terminal.iter().map(kind).eq(b.terminal.iter().map(kind))
        && fin(&a.state_bounds.lower) == fin(&b.state_bounds.lower)
        && fin(&a.state_bounds.upper) == fin(&b.state_bounds.upper)
        && fin(&a.control_bounds.lower) == fin(&b.control_bounds.lower)
        && fin(&a.control_bounds.upper) == fin(&b.control_bounds.upper)
        && matches!(
            (a.final_time, b.final_time),
            (FinalTime::Fixed(_), FinalTime::Fixed(_))
                | (FinalTime::Free { .. }, FinalTime::Free { .. })
        )
}

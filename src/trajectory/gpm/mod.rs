//! Gauss pseudospectral transcription on an hp mesh, solved by sequential convex programming
//! (penalized trust region with virtual control, PTR/SCvx style), every convex subproblem
//! solved by Clarabel or by the planner's own interior-point method (`trajectory::ipm`, with
//! the KKT matrix eliminated segment by segment: `ordering.rs`).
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
//! linearization is poor and vanishes at a converged, feasible solution. The subproblem's
//! solver is built once, on the first iteration, and then only updated (fixed sparsity
//! pattern, explicit zeros kept; Clarabel's presolve off).

// Index loops over nodes, states and rows mirror the equations; iterator chains would hide
// which index is which.
#![allow(clippy::needless_range_loop)]

use super::mesh::{Mesh, MeshError, Segment, build_segments};
use super::problem::{Boundary, FinalTime, InitialGuess, OptimalControlProblem, ProblemSpec};
use super::sparse::{Pattern, Values};
use crate::input::Validate;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use num_dual::Dual64;
use std::time::Instant;

mod assembly;
mod eval;
mod iteration;
mod model;
mod ordering;
mod qp;
mod scp;
mod settings;

pub use settings::{QpSolver, ScpSettings};

use eval::*;
use iteration::*;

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
    /// A solver setting is out of its range.
    #[error("SCP setting {0}")]
    Settings(crate::input::Invalid),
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

impl<const NX: usize, const NU: usize> Masks<NX, NU> {
    /// No entry structurally nonzero, for `np` path functions.
    fn none(np: usize) -> Self {
        Self {
            fx: [[false; NX]; NX],
            fu: [[false; NU]; NX],
            ft: [false; NX],
            gx: vec![[false; NX]; np],
            gu: vec![[false; NU]; np],
            gt: vec![false; np],
            rx: [false; NX],
            ru: [false; NU],
            rt: false,
            mx: [false; NX],
        }
    }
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

/// The subproblem's solver, built on the first iteration.
enum Backend {
    Clarabel(Box<DefaultSolver<f64>>),
    SegmentOrdered(Box<qp::SegmentOrdered>),
}

/// The solver and its data, built on the first iteration.
struct Qp {
    solver: Option<Backend>,
    a: Values,
    p: Values,
    a_csc: CscMatrix<f64>,
    p_csc: CscMatrix<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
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
    masks: Masks<NX, NU>,
    n_core: usize,
    n_dyn: usize,
    /// Rows with virtual control: the collocation rows.
    n_vc: usize,
    n_var: usize,
    n_eq: usize,
    n_ineq: usize,
    spec: ProblemSpec<NX, NU>,
    settings: ScpSettings,
    qp: Option<Qp>,
    /// The local (x, u) indices and pairs of them that appear in some second derivative of
    /// the dynamics, path constraints or Lagrange term.
    hess: model::HessianPattern,
    /// Rows (upper, lower) of each node's path constraints.
    path_rows: Vec<(Option<usize>, Option<usize>)>,
    /// Told of every [`ScpEvent`] ([`Gpm::set_observer`]).
    observer: Option<Observer>,
}

/// A callback told of the SCP iteration's events.
type Observer = Box<dyn FnMut(&ScpEvent) + Send>;

/// What the SCP iteration reports as it goes, to a [`Gpm::set_observer`] callback: the
/// diagnostics beyond the [`IterationLog`] every solution carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScpEvent {
    /// The subproblem's size, once, when the QP is first built.
    QpStructure {
        /// Variables (scaled states, controls, final time, virtual controls, slacks).
        variables: usize,
        /// Constraint rows.
        rows: usize,
        /// Equality rows among them.
        equalities: usize,
        /// Stored entries of the constraint matrix A.
        a_nonzeros: usize,
        /// Stored entries of the upper triangle of P.
        p_nonzeros: usize,
    },
    /// A trial step of SCP iteration `iteration` (0-based), before it is judged.
    Trial {
        /// The iteration.
        iteration: usize,
        /// Merit at the current iterate.
        merit: f64,
        /// The subproblem model's merit at the trial point.
        model: f64,
        /// Merit at the trial point.
        trial_merit: f64,
        /// The QP objective at the step, ½δᵀPδ + qᵀδ.
        qp_objective: f64,
        /// The trust-region term w·‖δ‖² of the step.
        trust_term: f64,
    },
    /// A second-order correction was tried on a trial step.
    SecondOrderCorrection {
        /// Merit after the correction.
        merit: f64,
        /// Merit of the uncorrected trial.
        trial_merit: f64,
        /// Largest scaled defect after the correction.
        defect: f64,
        /// Largest scaled defect of the uncorrected trial.
        trial_defect: f64,
    },
    /// Multipliers of an accepted subproblem's collocation rows.
    Duals {
        /// Largest |y|.
        max_abs: f64,
        /// Σ |y|.
        sum_abs: f64,
    },
}

impl<const NX: usize, const NU: usize> Gpm<NX, NU> {
    /// A transcription of `problem` under `spec` on `mesh`, with its structure probed once,
    /// at `guess`: the problem's function counts and terms, the scales of components without
    /// bounds or a given scale, and the sparsity of its derivatives. Later solves may change
    /// values, not that structure ([`Gpm::solve`]).
    pub fn new<P: OptimalControlProblem<NX, NU>>(
        problem: &P,
        spec: &ProblemSpec<NX, NU>,
        mesh: &Mesh,
        settings: ScpSettings,
        guess: &InitialGuess<NX, NU>,
    ) -> Result<Self, GpmError> {
        mesh.validate()?;
        settings.validate().map_err(GpmError::Settings)?;
        check_spec(spec)?;
        let mut gpm = Self::layout(spec, mesh, settings);
        gpm.probe(problem, guess);
        Ok(gpm)
    }

    /// The transcription's sizes and the scales its bounds give, before the problem is
    /// probed.
    fn layout(spec: &ProblemSpec<NX, NU>, mesh: &Mesh, settings: ScpSettings) -> Self {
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
        Self {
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
            masks: Masks::none(0),
            n_core,
            n_dyn,
            n_vc: NX * n_nodes,
            n_var: n_core,
            n_eq: 0,
            n_ineq: 0,
            spec: spec.clone(),
            settings,
            qp: None,
            hess: model::HessianPattern::default(),
            path_rows: Vec::new(),
            observer: None,
        }
    }

    /// Probe the problem's structure at `guess` (once, from [`Gpm::new`]).
    fn probe<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        guess: &InitialGuess<NX, NU>,
    ) {
        self.np = problem.path_count();
        self.nlr = problem.lagrange_residual_count();
        self.nmr = problem.mayer_residual_count();
        // A problem has a term or has not; asked once, at the guess's first point.
        let (x0g, u0g, t0g) = (
            guess.states.first().copied().unwrap_or([0.0; NX]),
            guess.controls.first().copied().unwrap_or([0.0; NU]),
            guess.times_s.first().copied().unwrap_or(self.spec.t0_s),
        );
        let xfg = guess.states.last().copied().unwrap_or(x0g);
        let tfg = guess.times_s.last().copied().unwrap_or(t0g);
        self.has_lagrange = problem.lagrange(&x0g, &u0g, t0g).is_some();
        self.has_mayer = problem.mayer(&x0g, &xfg, tfg).is_some();
        // A component without finite bounds or a given scale is scaled by the guess: a
        // problem posed in feet or in millimetres must not meet the QP solver at scale 1.
        let spec = &self.spec;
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
        self.masks = self.detect(problem, guess);
        self.hess = if self.settings.exact_hessian {
            self.detect_hessian(problem, guess)
        } else {
            model::HessianPattern::default()
        };
        self.n_var = self.n_core + 2 * self.n_vc + self.np * self.n_nodes;
    }

    /// Tell `observer` of every [`ScpEvent`] of the following solves (diagnostics; the
    /// iterates are the same with or without one).
    pub fn set_observer(&mut self, observer: impl FnMut(&ScpEvent) + Send + 'static) {
        self.observer = Some(Box::new(observer));
    }

    fn notify(&mut self, event: ScpEvent) {
        if let Some(f) = self.observer.as_mut() {
            f(&event);
        }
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
}

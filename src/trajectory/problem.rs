//! How a user poses an optimal-control problem: dynamics, bounds, path constraints, boundary
//! conditions, final time and costs.
//!
//! Costs come in two forms, both optional: plain terms (Mayer φ and Lagrange ℓ), which the
//! sequential convex solver linearizes, and least-squares residuals (½‖ρ‖²), which it
//! convexifies by Gauss–Newton, keeping their curvature. The total cost is
//!
//!   J = φ(x0, xf, tf) + ½‖ρ_M(xf, tf)‖² + ∫ [ℓ(x, u, t) + ½‖ρ_L(x, u, t)‖²] dt.

use crate::scalar::Real;

/// A boundary condition on one state component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Boundary {
    /// Free (only the state bounds apply).
    Free,
    /// Fixed to a value.
    Fixed(f64),
    /// Inside [lower, upper].
    Bounded {
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
}

/// The final time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FinalTime {
    /// Fixed final time, s.
    Fixed(f64),
    /// Free final time in [lower, upper], s.
    Free {
        /// Lower bound, s.
        lower: f64,
        /// Upper bound, s.
        upper: f64,
    },
}

/// Component-wise lower and upper bounds; ±∞ where there is none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds<const N: usize> {
    /// Lower bounds.
    pub lower: [f64; N],
    /// Upper bounds.
    pub upper: [f64; N],
}

impl<const N: usize> Bounds<N> {
    /// No bounds at all.
    pub fn unbounded() -> Self {
        Self {
            lower: [f64::NEG_INFINITY; N],
            upper: [f64::INFINITY; N],
        }
    }

    /// Symmetric bounds ±`m`.
    pub fn symmetric(m: [f64; N]) -> Self {
        Self {
            lower: m.map(|v| -v),
            upper: m,
        }
    }
}

/// Everything about a problem that is data rather than functions.
#[derive(Debug, Clone, PartialEq)]
pub struct ProblemSpec<const NX: usize, const NU: usize> {
    /// Initial time, s.
    pub t0_s: f64,
    /// Final time, fixed or free.
    pub final_time: FinalTime,
    /// State bounds, enforced at every node.
    pub state_bounds: Bounds<NX>,
    /// Control bounds, enforced at every collocation node.
    pub control_bounds: Bounds<NU>,
    /// Initial conditions.
    pub initial: [Boundary; NX],
    /// Terminal conditions.
    pub terminal: [Boundary; NX],
    /// Optional state scales (the solver works on (x − center)/scale); by default the half
    /// range of finite bounds, else the guess's half range (its magnitude where it is
    /// constant, 1 where it is zero). The solution reports the scales used.
    pub state_scale: Option<[f64; NX]>,
    /// Optional control scales, as for states.
    pub control_scale: Option<[f64; NU]>,
    /// Scale of the cost: the solver minimizes J / cost_scale.
    pub cost_scale: f64,
    /// Recovery window of the path constraints, s from t0 (0: none). At collocation points
    /// within it a path constraint is elastic: its violation is still penalized in the merit
    /// and in every subproblem (an ℓ1 penalty weighted by `ScpSettings::recovery_weight`,
    /// lighter than the slack weight outside the window), but it does not count against
    /// feasibility. A problem that starts at or beyond a path limit, as an online replan of a
    /// dispersed flight can, is then well posed: the excess it cannot undo is admitted, and
    /// the limit holds again after the window.
    pub path_recovery_s: f64,
}

impl<const NX: usize, const NU: usize> ProblemSpec<NX, NU> {
    /// A problem with free boundary conditions, no bounds and the given final time.
    pub fn new(t0_s: f64, final_time: FinalTime) -> Self {
        Self {
            t0_s,
            final_time,
            state_bounds: Bounds::unbounded(),
            control_bounds: Bounds::unbounded(),
            initial: [Boundary::Free; NX],
            terminal: [Boundary::Free; NX],
            state_scale: None,
            control_scale: None,
            cost_scale: 1.0,
            path_recovery_s: 0.0,
        }
    }
}

/// The functions of an optimal-control problem with `NX` states and `NU` controls.
///
/// Every function is generic over the scalar so the solver gets exact derivatives by
/// forward-mode dual numbers.
pub trait OptimalControlProblem<const NX: usize, const NU: usize> {
    /// Dynamics ẋ = f(x, u, t).
    fn dynamics<T: Real>(&self, x: &[T; NX], u: &[T; NU], t: T) -> [T; NX];

    /// Number of path constraints g(x, u, t), enforced at every collocation node.
    fn path_count(&self) -> usize {
        0
    }
    /// Bounds (lower, upper) of path constraint `i`; ±∞ where there is none.
    fn path_bounds(&self, _i: usize) -> (f64, f64) {
        (f64::NEG_INFINITY, f64::INFINITY)
    }
    /// Path constraint values into `out` (length `path_count()`).
    fn path<T: Real>(&self, _x: &[T; NX], _u: &[T; NU], _t: T, _out: &mut [T]) {}

    /// Mayer term φ(x0, xf, tf); `None` (the default) for a problem without one. A problem
    /// returns `Some` for every argument or for none: the solver asks once, at the guess.
    fn mayer<T: Real>(&self, _x0: &[T; NX], _xf: &[T; NX], _tf: T) -> Option<T> {
        None
    }
    /// Number of Mayer least-squares residuals.
    fn mayer_residual_count(&self) -> usize {
        0
    }
    /// Mayer residuals ρ_M(xf, tf) into `out`; they add ½‖ρ_M‖² to the cost.
    fn mayer_residuals<T: Real>(&self, _xf: &[T; NX], _tf: T, _out: &mut [T]) {}

    /// Lagrange integrand ℓ(x, u, t); `None` (the default) for a problem without one, with
    /// the same rule as [`OptimalControlProblem::mayer`].
    fn lagrange<T: Real>(&self, _x: &[T; NX], _u: &[T; NU], _t: T) -> Option<T> {
        None
    }
    /// Number of Lagrange least-squares residuals.
    fn lagrange_residual_count(&self) -> usize {
        0
    }
    /// Lagrange residuals ρ_L(x, u, t) into `out`; they add ∫ ½‖ρ_L‖² dt to the cost.
    fn lagrange_residuals<T: Real>(&self, _x: &[T; NX], _u: &[T; NU], _t: T, _out: &mut [T]) {}
}

/// A sampled initial guess: times (s, ascending, first = t0, last = the final-time guess),
/// states and controls at those times. Node values are interpolated linearly.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialGuess<const NX: usize, const NU: usize> {
    /// Sample times, s.
    pub times_s: Vec<f64>,
    /// States at the sample times.
    pub states: Vec<[f64; NX]>,
    /// Controls at the sample times.
    pub controls: Vec<[f64; NU]>,
}

impl<const NX: usize, const NU: usize> InitialGuess<NX, NU> {
    /// Linear interpolation at `t` (clamped to the sampled span).
    pub fn at(&self, t: f64) -> ([f64; NX], [f64; NU]) {
        let ts = &self.times_s;
        let n = ts.len();
        if n == 1 || t <= ts[0] {
            return (self.states[0], self.controls[0]);
        }
        if t >= ts[n - 1] {
            return (self.states[n - 1], self.controls[n - 1]);
        }
        let k = ts.partition_point(|&v| v <= t).clamp(1, n - 1);
        let a = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
        let lerp = |p: f64, q: f64| p + a * (q - p);
        (
            std::array::from_fn(|i| lerp(self.states[k - 1][i], self.states[k][i])),
            std::array::from_fn(|i| lerp(self.controls[k - 1][i], self.controls[k][i])),
        )
    }

    /// The final-time guess (the last sample time).
    pub fn final_time_s(&self) -> f64 {
        *self
            .times_s
            .last()
            .expect("a guess has at least one sample")
    }
}

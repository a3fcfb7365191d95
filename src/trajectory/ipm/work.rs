//! The interior-point method's iterate and the vectors its iterations write, kept across
//! iterations and solves.

use super::bounds::Reduction;

/// The iterate in the scaled problem.
pub(super) struct Point {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub s: Vec<f64>,
}

/// The residuals of a point, scaled problem.
#[derive(Default)]
pub(super) struct Residuals {
    pub dual: Vec<f64>,
    pub primal: Vec<f64>,
}

/// A refined KKT solve: the solution and the refinement's residual, correction, trial point
/// and trial residual (n + m each), and the reduced system's right-hand side.
#[derive(Default)]
pub(super) struct KktSolve {
    pub sol: Vec<f64>,
    pub resid: Vec<f64>,
    pub correction: Vec<f64>,
    pub trial: Vec<f64>,
    pub trial_resid: Vec<f64>,
    pub reduced: Vec<f64>,
}

/// The vectors an iteration writes, kept across iterations and solves, so that the loop
/// allocates nothing (0.6 % of the first regression replan's instructions, docs/trajectory.md).
#[derive(Default)]
pub(super) struct Work {
    /// W = S Z⁻¹ on the inequality rows (m; unread on the equality rows).
    pub w: Vec<f64>,
    /// The KKT matrix's row diagonal (its general rows) and the bound variables' diagonal.
    pub diag: Vec<f64>,
    pub bound_diag: Vec<f64>,
    /// A direction's complementarity target s∘z (m).
    pub shift: Vec<f64>,
    /// A direction's complementarity term of the right-hand side (m).
    pub rc: Vec<f64>,
    /// A direction's right-hand side (n + m).
    pub rhs: Vec<f64>,
    /// The last direction's (dx, dy) in `solve.sol` and its ds (m).
    pub solve: KktSolve,
    pub ds: Vec<f64>,
    /// The current point's residuals.
    pub res: Residuals,
    /// The stopping rule's unscaled x and P x (n each).
    pub x: Vec<f64>,
    pub px: Vec<f64>,
}

impl Work {
    /// Vectors of the sizes a problem of `n` variables and `m` rows needs, `reduction`'s
    /// rows kept in the KKT matrix.
    pub fn sized(n: usize, m: usize, reduction: &Reduction) -> Self {
        let mut w = Self::default();
        for v in [&mut w.w, &mut w.shift, &mut w.rc, &mut w.ds] {
            v.resize(m, 0.0);
        }
        w.diag.resize(reduction.general.len(), 0.0);
        w.bound_diag.resize(reduction.bound_vars.len(), 0.0);
        w.x.resize(n, 0.0);
        w.px.resize(n, 0.0);
        w
    }
}

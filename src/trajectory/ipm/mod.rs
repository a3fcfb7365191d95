//! A primal–dual interior-point solver for the convex subproblems of the SCP,
//!
//!   min ½ xᵀPx + qᵀx   s.t.   A x + s = b,   s ∈ {0}^{m_eq} × ℝ₊^{m − m_eq},
//!
//! with Mehrotra's predictor–corrector, Ruiz equilibration and one sparse LDLᵀ factorization
//! of the quasi-definite KKT matrix per iteration, in an elimination order the caller gives.
//! The inequality rows of a single entry (bounds) are eliminated by hand before the matrix is
//! factored (`bounds`).
//!
//! Written here rather than taken from Clarabel (which the planner also uses): Clarabel orders
//! its KKT matrix by AMD and takes no ordering from its caller, and the transcription's chain
//! of mesh segments factors in half the operations when each segment's interior is eliminated
//! before the segment boundaries (docs/trajectory.md, "An elimination order by segment"). The
//! factorization itself is Clarabel's QDLDL, which does take an ordering.

// Index loops over columns, rows and their entries mirror the compressed-column format;
// iterator chains would hide which index is which.
#![allow(clippy::needless_range_loop)]

use crate::trajectory::sparse::{csc_mul_sub, symmetric_upper_mul_add};
use bounds::Reduction;
use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};
use kkt::{KktMap, kkt_pattern};
use scaling::{Scaled, equilibrate};
use work::{KktSolve, Point, Residuals, Work};

mod bounds;
mod kkt;
mod scaling;
mod work;

/// Stopping rules and numerical settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IpmSettings {
    /// Most interior-point iterations.
    pub max_iterations: u32,
    /// Relative primal and dual residual at a solution.
    pub tol_feas: f64,
    /// Absolute duality gap at a solution.
    pub tol_gap_abs: f64,
    /// Relative duality gap at a solution.
    pub tol_gap_rel: f64,
    /// Fraction of the step to the cone's boundary taken.
    pub max_step_fraction: f64,
    /// Static regularization of the KKT matrix's diagonal (both signs).
    pub static_regularization: f64,
    /// Residual at which iterative refinement of a KKT solve stops (relative and absolute).
    pub refinement_tolerance: f64,
    /// Most refinement steps per KKT solve.
    pub refinement_max_steps: u32,
    /// Ruiz equilibration passes.
    pub equilibration_passes: u32,
}

impl Default for IpmSettings {
    /// Clarabel's defaults where the two share a setting.
    fn default() -> Self {
        Self {
            max_iterations: 200,
            tol_feas: 1e-8,
            tol_gap_abs: 1e-8,
            tol_gap_rel: 1e-8,
            max_step_fraction: 0.99,
            static_regularization: 1e-8,
            refinement_tolerance: 1e-10,
            refinement_max_steps: 10,
            equilibration_passes: 10,
        }
    }
}

/// Why a solver could not be built for a problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IpmError {
    /// P, q, A and b do not fit together (or more equality rows than rows).
    #[error(
        "inconsistent problem dimensions: P {p}, q {q}, A {m} × {n}, b {b}, {n_eq} equality rows"
    )]
    Dimensions {
        /// P's order.
        p: usize,
        /// q's length.
        q: usize,
        /// A's rows.
        m: usize,
        /// A's columns.
        n: usize,
        /// b's length.
        b: usize,
        /// Equality rows.
        n_eq: usize,
    },
    /// The elimination order is not a permutation of the KKT matrix's indices, or QDLDL
    /// refused the matrix.
    #[error("the KKT factorization could not be set up: {0}")]
    Factorization(String),
    /// A given start's x or z does not fit the problem.
    #[error(
        "a start with x of length {x} and z of length {z} for a problem of {n} variables and {m} rows"
    )]
    StartDimensions {
        /// The start's x length.
        x: usize,
        /// The start's z length.
        z: usize,
        /// The problem's variables.
        n: usize,
        /// The problem's rows.
        m: usize,
    },
}

/// Where a solve starts.
#[derive(Debug, Clone, Copy)]
pub enum Start<'a> {
    /// Mehrotra's: the regularized least-squares point of [P Aᵀ; A −I], slacks and
    /// multipliers shifted into the cone.
    LeastSquares,
    /// A given primal point and multipliers (unscaled, z one per row), the slacks b − A x;
    /// on the inequality rows slacks and multipliers are raised to at least `floor` in the
    /// equilibrated problem, so that the start is interior and no complementarity product
    /// is far below the rest.
    Given {
        /// Primal point.
        x: &'a [f64],
        /// Multipliers.
        z: &'a [f64],
        /// Least slack and multiplier of an inequality row, equilibrated.
        floor: f64,
    },
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IpmStatus {
    /// Residuals and gap within the tolerances.
    Solved,
    /// The iteration limit came first.
    MaxIterations,
    /// A factorization failed or an iterate was not finite.
    NumericalError,
}

/// The problem data: P by its upper triangle, A with the equality rows first.
#[derive(Debug, Clone, Copy)]
pub struct QpData<'a> {
    /// Upper triangle of P (n × n).
    pub p: &'a CscMatrix<f64>,
    /// Linear cost (n).
    pub q: &'a [f64],
    /// Constraint matrix (m × n).
    pub a: &'a CscMatrix<f64>,
    /// Right-hand side (m).
    pub b: &'a [f64],
}

/// The solver for one sparsity pattern: the symbolic factorization is done once, each
/// [`QpIpm::solve`] takes new values of the same pattern.
pub struct QpIpm {
    n: usize,
    m: usize,
    n_eq: usize,
    settings: IpmSettings,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    /// The single-entry inequality rows, kept out of the KKT matrix.
    reduction: Reduction,
    map: KktMap,
    kkt_values: Vec<f64>,
    /// The KKT diagonal slots of the bound variables; `kkt_values` holds their values before
    /// the bound rows' terms (P's diagonal and the static regularization).
    bound_slots: Vec<usize>,
    factor: QDLDLFactorisation<f64>,
    scaled: Scaled,
    /// Every KKT slot, for loading all values at once.
    all_slots: Vec<usize>,
    /// The iteration's vectors, kept across iterations and solves.
    work: Work,
    /// Primal solution x.
    pub x: Vec<f64>,
    /// Slacks s = b − A x.
    pub s: Vec<f64>,
    /// Multipliers of all rows (P x + q + Aᵀz = 0).
    pub z: Vec<f64>,
    /// Iterations of the last solve.
    pub iterations: u32,
    /// How the last solve ended.
    pub status: IpmStatus,
}

impl QpIpm {
    /// A solver for problems with the pattern of `data` (explicit zeros are part of the
    /// pattern), `n_eq` equality rows first, eliminated in `order` (a permutation of the KKT
    /// matrix's n + m indices: variables, then rows; None: AMD).
    pub fn new(
        data: &QpData,
        n_eq: usize,
        order: Option<Vec<usize>>,
        settings: IpmSettings,
    ) -> Result<Self, IpmError> {
        let (n, m) = (data.a.n, data.a.m);
        if data.p.n != n || data.q.len() != n || data.b.len() != m || n_eq > m {
            return Err(IpmError::Dimensions {
                p: data.p.n,
                q: data.q.len(),
                m,
                n,
                b: data.b.len(),
                n_eq,
            });
        }
        let reduction = Reduction::of(data.a, n_eq);
        let (kkt, map) = kkt_pattern(data.p, &reduction.a);
        let mut signs = vec![1i8; n];
        signs.extend(std::iter::repeat_n(-1i8, reduction.general.len()));
        // The construction's factorization is symbolic only (`logical`): the values come with
        // each solve, whose first step refactors, and a numeric factorization of the pattern's
        // zeros would be a whole factorization thrown away (3 % of a replan).
        let kkt_values = kkt.nzval.clone();
        let mut opts = QDLDLSettingsBuilder::default();
        opts.Dsigns(signs)
            .logical(true)
            .regularize_enable(true)
            .regularize_eps(1e-13)
            .regularize_delta(2e-7);
        if let Some(order) = order {
            if order.len() != n + m {
                return Err(IpmError::Factorization(format!(
                    "an elimination order of {} indices for a KKT matrix of {}",
                    order.len(),
                    n + m
                )));
            }
            opts.perm(reduction.order(&order, n));
        }
        let opts = opts
            .build()
            .map_err(|e| IpmError::Factorization(e.to_string()))?;
        let factor = QDLDLFactorisation::new(&kkt, Some(opts))
            .map_err(|e| IpmError::Factorization(format!("{e:?}")))?;
        Ok(Self {
            n,
            m,
            n_eq,
            settings,
            p_colptr: data.p.colptr.clone(),
            p_rowval: data.p.rowval.clone(),
            a_colptr: data.a.colptr.clone(),
            a_rowval: data.a.rowval.clone(),
            bound_slots: reduction
                .bound_vars
                .iter()
                .map(|&j| map.diag_x[j])
                .collect(),
            work: Work::sized(n, m, &reduction),
            reduction,
            map,
            kkt_values,
            factor,
            scaled: Scaled::default(),
            all_slots: (0..kkt.nzval.len()).collect(),
            x: vec![0.0; n],
            s: vec![0.0; m],
            z: vec![0.0; m],
            iterations: 0,
            status: IpmStatus::MaxIterations,
        })
    }

    /// Solve with the values of `data` (the pattern given to [`QpIpm::new`]) from Mehrotra's
    /// start.
    pub fn solve(&mut self, data: &QpData) -> IpmStatus {
        self.solve_from(data, Start::LeastSquares)
            .unwrap_or(IpmStatus::NumericalError)
    }

    /// Solve with the values of `data` from `start`.
    pub fn solve_from(&mut self, data: &QpData, start: Start) -> Result<IpmStatus, IpmError> {
        if let Start::Given { x, z, .. } = start
            && (x.len() != self.n || z.len() != self.m)
        {
            return Err(IpmError::StartDimensions {
                x: x.len(),
                z: z.len(),
                n: self.n,
                m: self.m,
            });
        }
        self.scaled = equilibrate(data, self.settings.equilibration_passes);
        self.load_data();
        let mut work = std::mem::take(&mut self.work);
        let first = match start {
            Start::LeastSquares => self.initial_point(&mut work),
            Start::Given { x, z, floor } => Some(self.given_point(x, z, floor)),
        };
        let status = match first {
            Some(mut pt) => {
                let (it, status) = self.iterate(&mut pt, &mut work, data);
                self.finish(Some(&pt), it, status)
            }
            None => self.finish(None, 0, IpmStatus::NumericalError),
        };
        self.work = work;
        Ok(status)
    }

    /// Predictor–corrector steps from `pt` until the stopping rule holds, a step fails or
    /// the iterations run out; the iterations taken and how they ended.
    fn iterate(&mut self, pt: &mut Point, work: &mut Work, data: &QpData) -> (u32, IpmStatus) {
        let mut it = 0;
        while it < self.settings.max_iterations {
            self.residuals(pt, &mut work.res);
            if self.converged(pt, &work.res, data, &mut work.x, &mut work.px) {
                return (it, IpmStatus::Solved);
            }
            if !self.step(pt, work) {
                return (it, IpmStatus::NumericalError);
            }
            it += 1;
        }
        (it, IpmStatus::MaxIterations)
    }

    /// Write the scaled P, A and the static regularization into the KKT values.
    fn load_data(&mut self) {
        let sc = &self.scaled;
        let v = &mut self.kkt_values;
        v.iter_mut().for_each(|x| *x = 0.0);
        for (k, &slot) in self.map.p.iter().enumerate() {
            v[slot] += sc.p[k];
        }
        for (k, &slot) in self.map.a.iter().enumerate() {
            v[slot] += sc.a[self.reduction.a_src[k]];
        }
        for &slot in &self.map.diag_x {
            v[slot] += self.settings.static_regularization;
        }
        self.factor.update_values(&self.all_slots, v);
    }

    /// Factor the KKT matrix with −W − δ on the inequality rows (W = S Z⁻¹) and −δ on the
    /// equality rows, the bound rows' terms on their variables' diagonal.
    fn factor_with(&mut self, w: &[f64], diag: &mut [f64], bound_diag: &mut [f64]) -> bool {
        let delta = self.settings.static_regularization;
        for (d, &r) in diag.iter_mut().zip(&self.reduction.general) {
            *d = if r < self.n_eq { -delta } else { -w[r] - delta };
        }
        self.factor.update_values(&self.map.diag_z, diag);
        for (d, &slot) in bound_diag.iter_mut().zip(&self.bound_slots) {
            *d = self.kkt_values[slot];
        }
        self.reduction
            .add_bound_terms(&self.scaled.a, w, delta, bound_diag);
        self.factor.update_values(&self.bound_slots, bound_diag);
        self.factor.refactor().is_ok()
    }

    /// Mehrotra-style start: the regularized least-squares point of [P A'; A −I], both slack
    /// and multiplier shifted into the cone.
    fn initial_point(&mut self, work: &mut Work) -> Option<Point> {
        work.w.fill(1.0);
        if !self.factor_with(&work.w, &mut work.diag, &mut work.bound_diag) {
            return None;
        }
        work.rhs.clear();
        work.rhs.extend(self.scaled.q.iter().map(|v| -v));
        work.rhs.extend_from_slice(&self.scaled.b);
        if !self.kkt_solve(&work.rhs, &work.w, &mut work.solve) {
            return None;
        }
        let sol = &work.solve.sol;
        let x = sol[..self.n].to_vec();
        let mut y = sol[self.n..].to_vec();
        let mut s: Vec<f64> = y.iter().map(|v| -v).collect();
        for r in 0..self.n_eq {
            s[r] = 0.0;
        }
        shift_into_cone(&mut s[self.n_eq..]);
        shift_into_cone(&mut y[self.n_eq..]);
        Some(Point { x, y, s })
    }

    /// The point of [`Start::Given`] in the equilibrated problem.
    fn given_point(&self, x0: &[f64], z0: &[f64], floor: f64) -> Point {
        let sc = &self.scaled;
        let x: Vec<f64> = x0.iter().zip(&sc.d).map(|(x, d)| x / d).collect();
        let mut y: Vec<f64> = (0..self.m).map(|r| z0[r] * sc.c / sc.e[r]).collect();
        let mut s = sc.b.clone();
        let (colptr, rowval) = self.pattern_a();
        csc_mul_sub(colptr, rowval, &sc.a, &x, &mut s);
        s[..self.n_eq].iter_mut().for_each(|v| *v = 0.0);
        for r in self.n_eq..self.m {
            s[r] = s[r].max(floor);
            y[r] = y[r].max(floor);
        }
        Point { x, y, s }
    }

    /// The dual residual P x + q + Aᵀy and the primal residual A x + s − b.
    fn residuals(&self, pt: &Point, res: &mut Residuals) {
        let sc = &self.scaled;
        let Residuals { dual, primal } = res;
        dual.clear();
        dual.extend_from_slice(&sc.q);
        symmetric_upper_mul_add(&self.p_colptr, &self.p_rowval, &sc.p, &pt.x, dual);
        primal.clear();
        primal.extend(pt.s.iter().zip(&sc.b).map(|(s, b)| s - b));
        let (colptr, rowval) = self.pattern_a();
        for c in 0..self.n {
            for k in colptr[c]..colptr[c + 1] {
                let r = rowval[k];
                primal[r] += sc.a[k] * pt.x[c];
                dual[c] += sc.a[k] * pt.y[r];
            }
        }
    }

    /// Clarabel's stopping rule in the unscaled problem: residuals relative to the data's and
    /// the iterate's size, the gap absolute or relative to the smaller objective.
    fn converged(
        &self,
        pt: &Point,
        res: &Residuals,
        data: &QpData,
        x: &mut [f64],
        px: &mut [f64],
    ) -> bool {
        let sc = &self.scaled;
        let norm = |v: &mut dyn Iterator<Item = f64>| v.fold(0.0f64, |a, x| a.max(x.abs()));
        for ((u, x), d) in x.iter_mut().zip(&pt.x).zip(&sc.d) {
            *u = x * d;
        }
        let pres = norm(&mut res.primal.iter().zip(&sc.e).map(|(r, e)| r / e));
        let dres = norm(&mut res.dual.iter().zip(&sc.d).map(|(r, d)| r / (d * sc.c)));
        px.fill(0.0);
        symmetric_upper_mul_add(&self.p_colptr, &self.p_rowval, &data.p.nzval, x, px);
        let xpx: f64 = x.iter().zip(px.iter()).map(|(a, b)| a * b).sum();
        let qx: f64 = x.iter().zip(data.q).map(|(a, b)| a * b).sum();
        let by: f64 = (0..self.m)
            .map(|r| data.b[r] * pt.y[r] * sc.e[r] / sc.c)
            .sum();
        let pcost = 0.5 * xpx + qx;
        let dcost = -0.5 * xpx - by;
        let scale_p = 1.0f64
            .max(norm(&mut data.b.iter().copied()))
            .max(norm(&mut x.iter().copied()));
        let scale_d = 1.0f64
            .max(norm(&mut data.q.iter().copied()))
            .max(norm(&mut px.iter().copied()));
        let gap = (pcost - dcost).abs();
        let feasible =
            pres <= self.settings.tol_feas * scale_p && dres <= self.settings.tol_feas * scale_d;
        let small_gap = gap <= self.settings.tol_gap_abs
            || gap <= self.settings.tol_gap_rel * pcost.abs().min(dcost.abs()).max(1.0);
        feasible && small_gap
    }

    /// One predictor–corrector iteration; false if it could not be taken.
    fn step(&mut self, pt: &mut Point, work: &mut Work) -> bool {
        let (n, m, ne) = (self.n, self.m, self.n_eq);
        for r in ne..m {
            work.w[r] = pt.s[r] / pt.y[r];
        }
        if !self.factor_with(&work.w, &mut work.diag, &mut work.bound_diag) {
            return false;
        }
        let m_in = (m - ne).max(1) as f64;
        let mu: f64 = (ne..m).map(|r| pt.s[r] * pt.y[r]).sum::<f64>() / m_in;
        // Predictor: the complementarity target 0.
        work.shift.fill(0.0);
        if !self.direction(pt, work) {
            return false;
        }
        let (dy_a, ds_a) = (&work.solve.sol[n..], &work.ds);
        let alpha_a = self.max_step(pt, dy_a, ds_a).min(1.0);
        let mu_a: f64 = (ne..m)
            .map(|r| (pt.s[r] + alpha_a * ds_a[r]) * (pt.y[r] + alpha_a * dy_a[r]))
            .sum::<f64>()
            / m_in;
        let sigma = (mu_a / mu).clamp(0.0, 1.0).powi(3);
        // Corrector: centring σμ less the predictor's second-order term.
        for r in ne..m {
            work.shift[r] = sigma * mu - ds_a[r] * dy_a[r];
        }
        if !self.direction(pt, work) {
            return false;
        }
        let ((dx, dy), ds) = (work.solve.sol.split_at(n), &work.ds);
        let alpha = (self.settings.max_step_fraction * self.max_step(pt, dy, ds)).min(1.0);
        for i in 0..n {
            pt.x[i] += alpha * dx[i];
        }
        for r in 0..m {
            pt.y[r] += alpha * dy[r];
            pt.s[r] += alpha * ds[r];
        }
        alpha.is_finite() && pt.x.iter().chain(&pt.y).all(|v| v.is_finite())
    }

    /// The Newton direction for the complementarity target s∘z = `shift` (per inequality
    /// row): A_in dx − W dz = −r_p + (s∘z − shift)/z, ds = −(s∘z − shift)/z − W dz, for
    /// the shift, W and residuals in `work`; (dx, dz) go to `work.solve.sol`, ds to
    /// `work.ds`. False if the KKT solve is not finite.
    fn direction(&mut self, pt: &Point, work: &mut Work) -> bool {
        let (n, m, ne) = (self.n, self.m, self.n_eq);
        let Work {
            w,
            shift,
            rc,
            rhs,
            solve,
            ds,
            res,
            ..
        } = work;
        rhs.clear();
        rhs.extend(res.dual.iter().map(|v| -v));
        for r in 0..m {
            rc[r] = if r >= ne {
                pt.s[r] - shift[r] / pt.y[r]
            } else {
                0.0
            };
            rhs.push(-res.primal[r] + rc[r]);
        }
        if !self.kkt_solve(rhs, w, solve) {
            return false;
        }
        let dy = &solve.sol[n..];
        for r in 0..m {
            ds[r] = if r < ne { 0.0 } else { -rc[r] - w[r] * dy[r] };
        }
        true
    }

    /// Largest step keeping the inequality slacks and multipliers nonnegative.
    fn max_step(&self, pt: &Point, dy: &[f64], ds: &[f64]) -> f64 {
        let mut a = f64::INFINITY;
        for r in self.n_eq..self.m {
            if ds[r] < 0.0 {
                a = a.min(-pt.s[r] / ds[r]);
            }
            if dy[r] < 0.0 {
                a = a.min(-pt.y[r] / dy[r]);
            }
        }
        a
    }

    /// Solve the KKT system with the current factor, refined against the unregularized matrix
    /// [P Aᵀ; A −W] (W zero on the equality rows). As in Clarabel, refinement stops once a
    /// step no longer shrinks the residual by a factor of 5, and keeps the better point: near
    /// the end of a solve W spans 40 orders of magnitude and a refinement step can diverge.
    /// The solution goes to `out.sol`; false if it is not finite.
    fn kkt_solve(&mut self, rhs: &[f64], w: &[f64], out: &mut KktSolve) -> bool {
        const STOP_RATIO: f64 = 5.0;
        let KktSolve {
            sol,
            resid,
            correction,
            trial,
            trial_resid,
            reduced,
        } = out;
        self.factor_solve(rhs, w, reduced, sol);
        let tol = self.settings.refinement_tolerance;
        let scale = rhs.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let inf_norm = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        self.kkt_residual(rhs, sol, w, resid);
        let mut worst = inf_norm(resid);
        for _ in 0..self.settings.refinement_max_steps {
            if !worst.is_finite() || worst <= tol + tol * scale {
                break;
            }
            self.factor_solve(resid, w, reduced, correction);
            trial.clear();
            trial.extend(sol.iter().zip(correction.iter()).map(|(s, d)| s + d));
            self.kkt_residual(rhs, trial, w, trial_resid);
            let worst_next = inf_norm(trial_resid);
            // A NaN residual is no improvement either.
            if worst_next.is_nan() || worst_next >= worst {
                break;
            }
            let shrunk = worst_next * STOP_RATIO < worst;
            std::mem::swap(sol, trial);
            std::mem::swap(resid, trial_resid);
            worst = worst_next;
            if !shrunk {
                break;
            }
        }
        sol.iter().all(|v| v.is_finite())
    }

    /// `out` = K̃⁻¹ `rhs` with the factored (regularized) KKT matrix K̃, the bound rows
    /// eliminated through `reduced`.
    fn factor_solve(&mut self, rhs: &[f64], w: &[f64], reduced: &mut Vec<f64>, out: &mut Vec<f64>) {
        let (a, delta) = (&self.scaled.a, self.settings.static_regularization);
        self.reduction.reduce(rhs, a, w, delta, reduced);
        self.factor.solve(reduced);
        self.reduction.expand(reduced, rhs, a, w, delta, out);
    }

    /// `out` = rhs − K sol for K = [P Aᵀ; A −W].
    fn kkt_residual(&self, rhs: &[f64], sol: &[f64], w: &[f64], out: &mut Vec<f64>) {
        let (n, m, ne) = (self.n, self.m, self.n_eq);
        let sc = &self.scaled;
        out.clear();
        out.resize(n + m, 0.0);
        let (kx, kz) = out.split_at_mut(n);
        symmetric_upper_mul_add(&self.p_colptr, &self.p_rowval, &sc.p, &sol[..n], kx);
        let (colptr, rowval) = self.pattern_a();
        for c in 0..n {
            for j in colptr[c]..colptr[c + 1] {
                let r = rowval[j];
                kz[r] += sc.a[j] * sol[c];
                kx[c] += sc.a[j] * sol[n + r];
            }
        }
        for r in ne..m {
            kz[r] -= w[r] * sol[n + r];
        }
        for (v, b) in out.iter_mut().zip(rhs) {
            *v = b - *v;
        }
    }

    /// The solution in the unscaled problem.
    fn finish(&mut self, pt: Option<&Point>, iterations: u32, status: IpmStatus) -> IpmStatus {
        if let Some(pt) = pt {
            let sc = &self.scaled;
            for i in 0..self.n {
                self.x[i] = pt.x[i] * sc.d[i];
            }
            for r in 0..self.m {
                self.s[r] = pt.s[r] / sc.e[r];
                self.z[r] = pt.y[r] * sc.e[r] / sc.c;
            }
        }
        self.iterations = iterations;
        self.status = status;
        status
    }

    fn pattern_a(&self) -> (&[usize], &[usize]) {
        (&self.a_colptr, &self.a_rowval)
    }
}

/// Move `v` into the nonnegative orthant's interior: unchanged when its smallest entry is at
/// least 1, else shifted by 1 − min (Clarabel's rule for its symmetric cones).
fn shift_into_cone(v: &mut [f64]) {
    let lo = v.iter().fold(f64::INFINITY, |a, x| a.min(*x));
    if lo < 1.0 && lo.is_finite() {
        let shift = 1.0 - lo;
        v.iter_mut().for_each(|x| *x += shift);
    }
}

#[cfg(test)]
pub(crate) mod tests;

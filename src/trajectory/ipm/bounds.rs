//! Inequality rows with a single entry, a·x_j ≤ b (the variables' bounds, the sign rows of
//! the slacks and virtual controls: 5431 of a 12-state subproblem's 6960 rows), eliminated
//! from the KKT matrix before it is factored.
//!
//! Such a row's Newton equation a·dx_j − (W_r + δ)·dz_r = ρ_r gives dz_r = (a·dx_j − ρ_r)/(W_r + δ),
//! and substituted into variable j's equation it adds a²/(W_r + δ) to the diagonal and
//! a·ρ_r/(W_r + δ) to the right-hand side. That is what the LDLᵀ factorization does when it
//! pivots on the row first, with the same regularized pivot, so the solution is the same to
//! rounding; but the factorization and its triangular solves then work on a matrix of half
//! the dimension (10 891 → 5 460 on the first regression replan's 12-state subproblem).

use clarabel::algebra::CscMatrix;

/// One single-entry inequality row.
#[derive(Debug, Clone, Copy)]
struct Bound {
    /// Row of A.
    row: usize,
    /// Its variable.
    col: usize,
    /// The entry's index in A's values.
    slot: usize,
    /// Index of `col` in [`Reduction::bound_vars`].
    var: usize,
}

/// The KKT matrix without the single-entry inequality rows, and how to go between the full
/// system (n variables, m rows) and the reduced one (n variables, the general rows).
pub(super) struct Reduction {
    /// Rows kept in the KKT matrix: the equalities and the inequalities of several entries,
    /// ascending.
    pub general: Vec<usize>,
    bounds: Vec<Bound>,
    /// A over the general rows (renumbered in `general`'s order; values unset).
    pub a: CscMatrix<f64>,
    /// Each entry of the reduced A: its index in A's values.
    pub a_src: Vec<usize>,
    /// The variables with at least one bound row, ascending.
    pub bound_vars: Vec<usize>,
    /// Each row's index in `general`, or `usize::MAX` for a bound row.
    kept: Vec<usize>,
}

impl Reduction {
    /// The reduction of `a` whose first `n_eq` rows are equalities (always kept).
    pub fn of(a: &CscMatrix<f64>, n_eq: usize) -> Self {
        let (n, m) = (a.n, a.m);
        let mut count = vec![0usize; m];
        for &r in &a.rowval {
            count[r] += 1;
        }
        let is_bound = |r: usize| r >= n_eq && count[r] == 1;
        let general: Vec<usize> = (0..m).filter(|&r| !is_bound(r)).collect();
        let mut kept = vec![usize::MAX; m];
        for (g, &r) in general.iter().enumerate() {
            kept[r] = g;
        }
        let mut var_of = vec![usize::MAX; n];
        let mut bound_vars = Vec::new();
        let mut bounds = Vec::new();
        let (mut colptr, mut rowval, mut a_src) = (vec![0], Vec::new(), Vec::new());
        for c in 0..n {
            for k in a.colptr[c]..a.colptr[c + 1] {
                let r = a.rowval[k];
                if !is_bound(r) {
                    rowval.push(kept[r]);
                    a_src.push(k);
                    continue;
                }
                if var_of[c] == usize::MAX {
                    var_of[c] = bound_vars.len();
                    bound_vars.push(c);
                }
                bounds.push(Bound {
                    row: r,
                    col: c,
                    slot: k,
                    var: var_of[c],
                });
            }
            colptr.push(rowval.len());
        }
        let nz = rowval.len();
        let a = CscMatrix::new(general.len(), n, colptr, rowval, vec![0.0; nz]);
        Self {
            general,
            bounds,
            a,
            a_src,
            bound_vars,
            kept,
        }
    }

    /// A caller's elimination order of the full KKT matrix (variables, then rows) as an
    /// order of the reduced one: the bound rows left out, the others renumbered, the
    /// relative order kept.
    pub fn order(&self, order: &[usize], n: usize) -> Vec<usize> {
        order
            .iter()
            .filter_map(|&i| {
                if i < n {
                    Some(i)
                } else {
                    let g = self.kept.get(i - n).copied().unwrap_or(usize::MAX);
                    (g != usize::MAX).then_some(n + g)
                }
            })
            .collect()
    }

    /// The reduced diagonal of the bound variables: a²/(W_r + δ) of each of their rows added
    /// to `diag` (P's diagonal and the static regularization, in `bound_vars`' order).
    pub fn add_bound_terms(&self, a: &[f64], w: &[f64], delta: f64, diag: &mut [f64]) {
        for b in &self.bounds {
            let v = a[b.slot];
            diag[b.var] += v * v / (w[b.row] + delta);
        }
    }

    /// The reduced right-hand side (n + general rows) of the full `rhs` (n + m).
    pub fn reduce(&self, rhs: &[f64], a: &[f64], w: &[f64], delta: f64, out: &mut Vec<f64>) {
        let n = self.a.n;
        out.clear();
        out.extend_from_slice(&rhs[..n]);
        out.extend(self.general.iter().map(|&r| rhs[n + r]));
        for b in &self.bounds {
            out[b.col] += a[b.slot] * rhs[n + b.row] / (w[b.row] + delta);
        }
    }

    /// The full solution (n + m) from the reduced one `red` of the full right-hand side
    /// `rhs`: each bound row's dz_r = (a·dx_j − ρ_r)/(W_r + δ).
    pub fn expand(
        &self,
        red: &[f64],
        rhs: &[f64],
        a: &[f64],
        w: &[f64],
        delta: f64,
        out: &mut Vec<f64>,
    ) {
        let n = self.a.n;
        out.clear();
        out.resize(n + self.kept.len(), 0.0);
        out[..n].copy_from_slice(&red[..n]);
        for (g, &r) in self.general.iter().enumerate() {
            out[n + r] = red[n + g];
        }
        for b in &self.bounds {
            out[n + b.row] = (a[b.slot] * red[b.col] - rhs[n + b.row]) / (w[b.row] + delta);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows 0 (equality, one entry: kept), 1 (two entries), 2 and 3 (bounds on x1 and x0).
    fn sample() -> CscMatrix<f64> {
        // Columns: x0 in rows 1, 3; x1 in rows 0, 1, 2.
        CscMatrix::new(
            4,
            2,
            vec![0, 2, 5],
            vec![1, 3, 0, 1, 2],
            vec![2.0, -1.0, 1.0, 3.0, 0.5],
        )
    }

    #[test]
    fn the_reduced_solve_equals_the_full_one() {
        // The full KKT matrix [P Aᵀ; A −(W+δ)] with P = diag(4, 5), solved densely, against
        // the reduced system solved densely and expanded.
        let a = sample();
        let red = Reduction::of(&a, 1);
        assert_eq!(red.general, vec![0, 1]);
        assert_eq!(red.bound_vars, vec![0, 1]);
        let (w, delta) = ([0.0, 0.7, 0.2, 3.0], 1e-8);
        let rhs = [1.0, -2.0, 0.5, 0.3, -0.4, 0.9];
        let dense_a = [[0.0, 1.0], [2.0, 3.0], [0.0, 0.5], [-1.0, 0.0]];
        let mut k = nalgebra::DMatrix::<f64>::zeros(6, 6);
        k[(0, 0)] = 4.0;
        k[(1, 1)] = 5.0;
        for r in 0..4 {
            for c in 0..2 {
                k[(2 + r, c)] = dense_a[r][c];
                k[(c, 2 + r)] = dense_a[r][c];
            }
            k[(2 + r, 2 + r)] = -(w[r] + delta);
        }
        let full = k
            .lu()
            .solve(&nalgebra::DVector::from_row_slice(&rhs))
            .unwrap();
        let mut diag = [4.0, 5.0];
        red.add_bound_terms(&a.nzval, &w, delta, &mut diag);
        let mut kr = nalgebra::DMatrix::<f64>::zeros(4, 4);
        kr[(0, 0)] = diag[0];
        kr[(1, 1)] = diag[1];
        for (g, &r) in red.general.iter().enumerate() {
            for c in 0..2 {
                kr[(2 + g, c)] = dense_a[r][c];
                kr[(c, 2 + g)] = dense_a[r][c];
            }
            kr[(2 + g, 2 + g)] = -(w[r] + delta);
        }
        let mut reduced = Vec::new();
        red.reduce(&rhs, &a.nzval, &w, delta, &mut reduced);
        let sol = kr
            .lu()
            .solve(&nalgebra::DVector::from_vec(reduced))
            .unwrap();
        let mut out = Vec::new();
        red.expand(sol.as_slice(), &rhs, &a.nzval, &w, delta, &mut out);
        for i in 0..6 {
            assert!(
                (out[i] - full[i]).abs() < 1e-12,
                "{i}: {} vs {}",
                out[i],
                full[i]
            );
        }
    }

    #[test]
    fn an_order_loses_the_bound_rows_and_keeps_its_sequence() {
        let red = Reduction::of(&sample(), 1);
        // Full indices: x0 0, x1 1, rows 2…5; rows 2 and 3 (full 4, 5) are bounds.
        assert_eq!(red.order(&[5, 3, 0, 4, 2, 1], 2), vec![3, 0, 2, 1]);
    }
}

//! The transcription's constraints: the linearized constraint matrix A and its right-hand
//! side b of each subproblem (collocation and end-point rows, boundary conditions, bounds,
//! path constraints with their slacks), written through one traversal for the sparsity
//! pattern and the values. The quadratic model P, q is in `model.rs`.

#![allow(clippy::needless_range_loop)]

use super::*;

impl<const NX: usize, const NU: usize> Gpm<NX, NU> {
    /// Assemble A and b (and count rows) at iterate z̄ into `sink`: the collocation rows, the
    /// end-point rows, the fixed boundary conditions (equalities), then the bounds, the
    /// linearized path constraints and the signs of the virtual controls and slacks.
    pub(super) fn assemble_a<S: Sink>(
        &self,
        problem_bounds: &[(f64, f64)],
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        sink: &mut S,
        b: &mut Vec<f64>,
        path_rows: &mut Vec<(Option<usize>, Option<usize>)>,
    ) -> usize {
        b.clear();
        path_rows.clear();
        self.collocation_rows(z, nodes, sink, b);
        self.end_point_rows(sink, b);
        self.boundary_rows(sink, b);
        self.bound_rows(sink, b);
        self.path_constraint_rows(problem_bounds, z, nodes, sink, b, path_rows);
        self.slack_sign_rows(sink, b)
    }

    /// The collocation rows: Σ_m D_jm X_m − (Δs/2)·T·f linearized, less the virtual control.
    fn collocation_rows<S: Sink>(
        &self,
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        sink: &mut S,
        b: &mut Vec<f64>,
    ) {
        let m = &self.masks;
        let span = self.tf_of(z) - self.spec.t0_s;
        let vt = self.vt();
        let zt = z[vt];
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
    }

    /// End-point rows: X_end = X_start + Σ_j w_j (D X)_j, the Gauss quadrature of the
    /// collocated derivative. Equal to the GPM's X_end = X_start + (Δs/2)·T·Σ w_j f_j
    /// wherever the collocation rows hold, but linear and local to the state values, so it
    /// needs no Jacobians and no virtual control.
    fn end_point_rows<S: Sink>(&self, sink: &mut S, b: &mut Vec<f64>) {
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
    }

    /// The fixed boundary conditions and a fixed final time (equalities).
    fn boundary_rows<S: Sink>(&self, sink: &mut S, b: &mut Vec<f64>) {
        let vt = self.vt();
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
    }

    /// The bounds of states, controls and a free final time (A z ≤ b).
    fn bound_rows<S: Sink>(&self, sink: &mut S, b: &mut Vec<f64>) {
        let vt = self.vt();
        let mut row = b.len();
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
    }

    /// The linearized path constraints with their slacks; each node's (upper, lower) rows
    /// into `path_rows`.
    fn path_constraint_rows<S: Sink>(
        &self,
        problem_bounds: &[(f64, f64)],
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        sink: &mut S,
        b: &mut Vec<f64>,
        path_rows: &mut Vec<(Option<usize>, Option<usize>)>,
    ) {
        let m = &self.masks;
        let vt = self.vt();
        let zt = z[vt];
        let mut row = b.len();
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
    }

    /// The nonnegativity of the virtual controls and slacks; the row count.
    fn slack_sign_rows<S: Sink>(&self, sink: &mut S, b: &mut Vec<f64>) -> usize {
        let mut row = b.len();
        for v in self.n_core..self.n_var {
            sink.put(row, v, -1.0);
            b.push(0.0);
            row += 1;
        }
        row
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Real;
    use std::collections::BTreeMap;

    /// A dense sink: every entry put, summed by (row, column).
    #[derive(Default)]
    struct Dense(BTreeMap<(usize, usize), f64>);

    impl Sink for Dense {
        fn put(&mut self, row: usize, col: usize, v: f64) {
            *self.0.entry((row, col)).or_default() += v;
        }
    }

    /// Nonlinear in every state, control and time, with a path constraint on both sides: a
    /// falling, turning body with drag (no physics meant, only derivatives).
    struct Toy;

    impl OptimalControlProblem<3, 2> for Toy {
        fn dynamics<T: Real>(&self, x: &[T; 3], u: &[T; 2], t: T) -> [T; 3] {
            let (s, c) = u[0].sin_cos();
            [
                x[2] * s + t * T::from(0.1),
                x[2] * c * x[0].exp() * T::from(0.2),
                c * T::from(9.8) - x[2] * x[2] * u[1] * T::from(0.05),
            ]
        }
        fn path_count(&self) -> usize {
            1
        }
        fn path_bounds(&self, _i: usize) -> (f64, f64) {
            (-2.0, 3.0)
        }
        fn path<T: Real>(&self, x: &[T; 3], u: &[T; 2], t: T, out: &mut [T]) {
            out[0] = x[0] * x[1] + u[1] * u[1] - (t * T::from(0.3)).sin();
        }
        fn mayer<T: Real>(&self, _x0: &[T; 3], _xf: &[T; 3], tf: T) -> Option<T> {
            Some(tf)
        }
    }

    #[test]
    fn the_assembled_jacobians_match_finite_differences() {
        let mut spec = ProblemSpec::<3, 2>::new(
            0.0,
            FinalTime::Free {
                lower: 0.5,
                upper: 4.0,
            },
        );
        spec.state_bounds = crate::trajectory::Bounds {
            lower: [-5.0, -5.0, 0.0],
            upper: [5.0, 5.0, 20.0],
        };
        spec.control_bounds = crate::trajectory::Bounds {
            lower: [0.0, -1.0],
            upper: [3.0, 1.0],
        };
        spec.initial = [Boundary::Fixed(0.0), Boundary::Fixed(0.0), Boundary::Free];
        let guess = InitialGuess {
            times_s: vec![0.0, 2.0],
            states: vec![[0.0, 0.0, 1.0], [1.0, 2.0, 6.0]],
            controls: vec![[1.0, 0.2], [1.2, -0.3]],
        };
        let mesh = Mesh::uniform(3, 5);
        let settings = ScpSettings {
            max_iterations: 1,
            ..ScpSettings::default()
        };
        let gpm = Gpm::new(&Toy, &spec, &mesh, settings, &guess).unwrap();
        // A generic point near the guess, every variable moved.
        let mut z = gpm.initial_point(&guess);
        for (i, v) in z.iter_mut().take(gpm.n_core).enumerate() {
            *v += 0.05 * ((i as f64 * 0.7).sin());
        }
        let nodes = gpm.eval_nodes(&Toy, &z);
        let bounds: Vec<(f64, f64)> = (0..gpm.np).map(|p| Toy.path_bounds(p)).collect();
        let (mut a, mut b, mut path_rows) = (Dense::default(), Vec::new(), Vec::new());
        gpm.assemble_a(&bounds, &z, &nodes, &mut a, &mut b, &mut path_rows);
        let entry = |r: usize, c: usize| a.0.get(&(r, c)).copied().unwrap_or(0.0);

        // Central differences of the defects and path constraints in every core variable.
        let h = 1e-6;
        let (mut worst_defect, mut worst_path) = (0.0f64, 0.0f64);
        for c in 0..gpm.n_core {
            let (mut zp, mut zm) = (z.clone(), z.clone());
            zp[c] += h;
            zm[c] -= h;
            let (np_, nm_) = (gpm.eval_nodes(&Toy, &zp), gpm.eval_nodes(&Toy, &zm));
            let (dp, dm) = (gpm.defect_rows(&zp, &np_), gpm.defect_rows(&zm, &nm_));
            for r in 0..gpm.n_dyn {
                let fd = (dp[r] - dm[r]) / (2.0 * h);
                let err = (entry(r, c) - fd).abs() / (1.0 + fd.abs());
                worst_defect = worst_defect.max(err);
                assert!(
                    err < 1e-6,
                    "defect row {r}, column {c}: A {} vs {fd}",
                    entry(r, c)
                );
            }
            for g in 0..gpm.n_nodes {
                let fd = (np_[g].g[0] - nm_[g].g[0]) / (2.0 * h);
                let (upper, lower) = path_rows[g];
                let (upper, lower) = (upper.expect("finite upper"), lower.expect("finite lower"));
                // The upper row is g ≤ hi, the lower −g ≤ −lo: the same gradient, both signs.
                for (row, sign) in [(upper, 1.0), (lower, -1.0)] {
                    let err = (sign * entry(row, c) - fd).abs() / (1.0 + fd.abs());
                    worst_path = worst_path.max(err);
                    assert!(err < 1e-6, "path row {row} (node {g}), column {c}: {err:e}");
                }
            }
        }
        // The linearization is exact at z̄: A z̄ reproduces the defects there (b holds the
        // constant part).
        let d0 = gpm.defect_rows(&z, &nodes);
        for r in 0..gpm.n_dyn {
            let az: f64 = (0..gpm.n_core).map(|c| entry(r, c) * z[c]).sum();
            assert!(
                (az - b[r] - d0[r]).abs() < 1e-9 * (1.0 + d0[r].abs()),
                "row {r}: A z̄ − b = {} vs defect {}",
                az - b[r],
                d0[r]
            );
        }
        eprintln!("worst relative error: defects {worst_defect:.1e}, path {worst_path:.1e}");
    }
}

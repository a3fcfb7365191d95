//! The quadratic model of each subproblem: the upper triangle of P and the vector q (trust
//! region, exact penalties of virtual controls and slacks, Gauss–Newton on the cost's
//! residuals, exact second derivatives of the Lagrangian where the problem has them).

#![allow(clippy::needless_range_loop)]

use super::*;

impl<const NX: usize, const NU: usize> Gpm<NX, NU> {
    /// Assemble the upper triangle of P and the vector q at z̄: the trust region and the
    /// penalties, the Mayer term, then at every node its Lagrange term, the Gauss–Newton model
    /// of its residuals and the Lagrangian's Hessian.
    pub(super) fn assemble_p<P: OptimalControlProblem<NX, NU>, S: Sink>(
        &self,
        problem: &P,
        x: &Iterate<NX, NU>,
        weights: &Weights,
        sink: &mut S,
        q: &mut Vec<f64>,
    ) {
        q.clear();
        q.resize(self.n_var, 0.0);
        self.penalty_terms(x, weights, sink, q);
        self.mayer_terms(x, sink, q);
        for seg in &self.segs {
            for j in 0..seg.tau.len() {
                self.lagrange_terms(x, seg, j, q);
                self.lagrange_residual_terms(x, seg, j, sink, q);
                self.lagrangian_hessian(problem, x, seg, j, weights, sink, q);
            }
        }
    }

    /// The trust region w_tr‖z − z̄‖² on the core variables, the virtual controls' and the
    /// slacks' ℓ1 weights.
    fn penalty_terms<S: Sink>(
        &self,
        x: &Iterate<NX, NU>,
        weights: &Weights,
        sink: &mut S,
        q: &mut [f64],
    ) {
        let w_tr = weights.trust;
        for v in 0..self.n_core {
            sink.put(v, v, 2.0 * w_tr);
            q[v] = -2.0 * w_tr * x.z[v];
        }
        for r in 0..2 * self.n_vc {
            q[self.n_core + r] = weights.row_penalty[r % self.n_vc];
        }
        for (g, n) in x.nodes.iter().enumerate() {
            let w = self.slack_weight_at(n.t);
            for p in 0..self.np {
                q[self.vslack(g, p)] = w;
            }
        }
    }

    /// Mayer: linear part and Gauss–Newton on residuals.
    fn mayer_terms<S: Sink>(&self, x: &Iterate<NX, NU>, sink: &mut S, q: &mut [f64]) {
        let (z, bnd) = (&x.z[..], &x.bnd);
        let m = &self.masks;
        let wc = 1.0 / self.spec.cost_scale;
        let vt = self.vt();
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
    }

    /// The linear part of the Lagrange term at Gauss point `j` of `seg`.
    fn lagrange_terms(&self, x: &Iterate<NX, NU>, seg: &Segment, j: usize, q: &mut [f64]) {
        if !self.has_lagrange {
            return;
        }
        let (g, wc, span, vt) = (
            seg.first + j,
            1.0 / self.spec.cost_scale,
            self.span(x),
            self.vt(),
        );
        let e = &x.nodes[g];
        let w = seg.half * seg.w[j];
        for l in 0..NX {
            q[self.vx(g, l)] += wc * w * span * e.lx[l] * self.sx[l];
        }
        for l in 0..NU {
            q[self.vu(g, l)] += wc * w * span * e.lu[l] * self.su[l];
        }
        q[vt] += wc * w * (e.l + span * e.lt * seg.s_of(j)) * self.st;
    }

    /// Gauss–Newton on the Lagrange residuals at Gauss point `j` of `seg`.
    fn lagrange_residual_terms<S: Sink>(
        &self,
        x: &Iterate<NX, NU>,
        seg: &Segment,
        j: usize,
        sink: &mut S,
        q: &mut [f64],
    ) {
        if self.nlr == 0 {
            return;
        }
        let m = &self.masks;
        let (g, wc, span, vt) = (
            seg.first + j,
            1.0 / self.spec.cost_scale,
            self.span(x),
            self.vt(),
        );
        let e = &x.nodes[g];
        let (sj, w) = (seg.s_of(j), seg.half * seg.w[j]);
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
        self.gauss_newton(&vars, self.nlr, &|r| sq * e.r[r], &jac, &x.z, wc, sink, q);
    }

    /// The Lagrangian's Hessian at Gauss point `j` of `seg`, with the last accepted
    /// subproblem's multipliers (zero before there are any): ½(z − z̄)ᵀH(z − z̄), H into P and
    /// −H z̄ into q.
    #[allow(clippy::too_many_arguments)]
    fn lagrangian_hessian<P: OptimalControlProblem<NX, NU>, S: Sink>(
        &self,
        problem: &P,
        x: &Iterate<NX, NU>,
        seg: &Segment,
        j: usize,
        weights: &Weights,
        sink: &mut S,
        q: &mut [f64],
    ) {
        if self.hess.vars.is_empty() {
            return;
        }
        let (g, wc, span) = (seg.first + j, 1.0 / self.spec.cost_scale, self.span(x));
        let e = &x.nodes[g];
        let w = seg.half * seg.w[j];
        let h = match &weights.duals {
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
            None => vec![0.0; self.hess.vars.len().pow(2)],
        };
        let nh = self.hess.vars.len();
        let var = |a: usize| {
            let v = self.hess.vars[a];
            if v < NX {
                self.vx(g, v)
            } else {
                self.vu(g, v - NX)
            }
        };
        for a in 0..nh {
            for bb in a..nh {
                sink.put(var(a), var(bb), h[a * nh + bb]);
            }
            let hz: f64 = (0..nh).map(|bb| h[a * nh + bb] * x.z[var(bb)]).sum();
            q[var(a)] -= hz;
        }
    }

    /// The iterate's time span T = t_f − t_0, s.
    fn span(&self, x: &Iterate<NX, NU>) -> f64 {
        self.tf_of(&x.z) - self.spec.t0_s
    }

    /// Active variables and pairs of the node Hessians, from second derivatives at sample
    /// points.
    pub(super) fn detect_hessian<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        guess: &InitialGuess<NX, NU>,
    ) -> HessianPattern {
        let all: Vec<usize> = (0..NX + NU).collect();
        let every_pair = upper_pairs(all.len());
        let mut nonzero = vec![false; all.len() * all.len()];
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
            let h = self.raw_hessian(problem, &e, 1.0, &mu, &nu, 1.0, &all, &every_pair);
            for (flag, v) in nonzero.iter_mut().zip(&h) {
                *flag |= *v != 0.0;
            }
        }
        let n = all.len();
        let vars: Vec<usize> = (0..n)
            .filter(|&a| (0..n).any(|b| nonzero[a * n + b]))
            .collect();
        let pairs = upper_pairs(vars.len())
            .into_iter()
            .filter(|&(a, b)| nonzero[vars[a] * n + vars[b]])
            .collect();
        HessianPattern { vars, pairs }
    }

    /// Hessian over `vars` (scaled variables) of
    /// h = span·Σ μ_i f_i + Σ ν_p g_p + lag_w·ℓ at the node, dense row-major, evaluated at
    /// `pairs` (a ≤ b, indices into `vars`; the other entries are zero).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn raw_hessian<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        e: &NodeEval<NX, NU>,
        span: f64,
        mu: &[f64; NX],
        nu: &[f64],
        lag_w: f64,
        vars: &[usize],
        pairs: &[(usize, usize)],
    ) -> Vec<f64> {
        use num_dual::HyperDual64;
        let n = vars.len();
        let mut h = vec![0.0; n * n];
        let mut gd = vec![HyperDual64::from(0.0); self.np];
        let scale = |v: usize| if v < NX { self.sx[v] } else { self.su[v - NX] };
        for &(a, b) in pairs {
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
        h
    }

    /// The node's Lagrangian Hessian over the active variables, projected on the PSD cone.
    pub(super) fn node_hessian<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        e: &NodeEval<NX, NU>,
        span: f64,
        mu: &[f64; NX],
        nu: &[f64],
        lag_w: f64,
    ) -> Vec<f64> {
        let n = self.hess.vars.len();
        let h = self.raw_hessian(
            problem,
            e,
            span,
            mu,
            nu,
            lag_w,
            &self.hess.vars,
            &self.hess.pairs,
        );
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
    pub(super) fn gauss_newton<S: Sink>(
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
}

/// Which second derivatives a node Hessian has: the (x, u) variables that appear in one, and
/// the pairs of them whose derivative is not identically zero. Of the 12-state replan's 66
/// pairs of 11 variables, 30 are zero: leaving them out takes 29 % of `raw_hessian`'s
/// instructions (docs/trajectory.md, session 27).
#[derive(Debug, Clone, Default)]
pub(super) struct HessianPattern {
    /// Local (x, u) indices, ascending.
    pub vars: Vec<usize>,
    /// (a, b), a ≤ b, indices into `vars`.
    pub pairs: Vec<(usize, usize)>,
}

/// Every (a, b) with a ≤ b < n, row by row.
fn upper_pairs(n: usize) -> Vec<(usize, usize)> {
    (0..n).flat_map(|a| (a..n).map(move |b| (a, b))).collect()
}

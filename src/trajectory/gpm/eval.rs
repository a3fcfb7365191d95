//! The transcription's evaluation: the initial point, the problem functions and their
//! derivatives at the nodes and the boundary, defects, path violations and costs, and the
//! scaling and structure checks of a problem specification.

#![allow(clippy::needless_range_loop)]

use super::*;

impl<const NX: usize, const NU: usize> Gpm<NX, NU> {
    pub(super) fn initial_point(&self, guess: &InitialGuess<NX, NU>) -> Vec<f64> {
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

    pub(super) fn detect<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        guess: &InitialGuess<NX, NU>,
    ) -> Masks<NX, NU> {
        let mut m = Masks {
            rt: self.has_lagrange || self.nlr > 0,
            ..Masks::none(self.np)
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

    pub(super) fn eval_node<P: OptimalControlProblem<NX, NU>>(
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

    pub(super) fn eval_nodes<P: OptimalControlProblem<NX, NU>>(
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

    pub(super) fn eval_boundary_at<P: OptimalControlProblem<NX, NU>>(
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

    pub(super) fn eval_boundary<P: OptimalControlProblem<NX, NU>>(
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

    /// Largest absolute scaled defect at z, and the defects' ℓ1 penalty: each collocation row
    /// weighted by its own penalty (`row_penalty`), the (linear) end-point rows and any row
    /// without one by the virtual-control weight.
    pub(super) fn defects(
        &self,
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        row_penalty: &[f64],
    ) -> (f64, f64) {
        let d = self.defect_rows(z, nodes);
        let worst = d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let w = self.settings.virtual_control_weight;
        let pen: f64 = d
            .iter()
            .enumerate()
            .map(|(r, v)| v.abs() * row_penalty.get(r).copied().unwrap_or(w))
            .sum();
        if pen.is_finite() {
            (worst, pen)
        } else {
            (f64::INFINITY, f64::INFINITY)
        }
    }

    /// Scaled dynamics defects in constraint-row order (collocation rows, then quadrature).
    pub(super) fn defect_rows(&self, z: &[f64], nodes: &[NodeEval<NX, NU>]) -> Vec<f64> {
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
    pub(super) fn path_violation<P: OptimalControlProblem<NX, NU>>(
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
    pub(super) fn recovery_penalty<P: OptimalControlProblem<NX, NU>>(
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
    pub(super) fn slack_weight_at(&self, t: f64) -> f64 {
        if self.elastic(t) {
            self.settings.recovery_weight
        } else {
            self.settings.slack_weight
        }
    }

    /// True at times within the path constraints' recovery window.
    pub(super) fn elastic(&self, t: f64) -> bool {
        t - self.spec.t0_s < self.spec.path_recovery_s
    }

    /// The Mayer cost plus the Gauss quadrature of `integrand` over the nodes.
    pub(super) fn with_quadrature(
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
    pub(super) fn primary_cost(
        &self,
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        b: &BoundaryEval<NX>,
    ) -> f64 {
        self.with_quadrature(z, nodes, b, |n| n.l)
    }

    pub(super) fn cost(&self, z: &[f64], nodes: &[NodeEval<NX, NU>], b: &BoundaryEval<NX>) -> f64 {
        self.with_quadrature(z, nodes, b, |n| {
            n.l + 0.5 * n.r.iter().map(|r| r * r).sum::<f64>()
        })
    }
}

/// Mark the entries of a (∂/∂x, ∂/∂u) row that are nonzero.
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

/// How far path constraint `p` is outside its bounds at node `n` (0 within them).
pub(super) fn violation<P: OptimalControlProblem<NX, NU>, const NX: usize, const NU: usize>(
    problem: &P,
    n: &NodeEval<NX, NU>,
    p: usize,
) -> f64 {
    let (lo, hi) = problem.path_bounds(p);
    (n.g[p] - hi).max(lo - n.g[p]).max(0.0)
}

/// Both bounds finite and apart: the half range scales the component.
pub(super) fn bounded(lo: f64, hi: f64) -> bool {
    lo.is_finite() && hi.is_finite() && hi > lo
}

/// Scale and centre of a component without bounds, from its guess values: the half range,
/// or the magnitude where the guess is constant, or 1 where it is zero throughout.
pub(super) fn guess_scale(values: impl Iterator<Item = f64>) -> (f64, f64) {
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

pub(super) fn scales<const N: usize>(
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
pub(super) fn empty_range(lo: f64, hi: f64) -> bool {
    lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less)
}

pub(super) fn check_spec<const NX: usize, const NU: usize>(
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

pub(super) fn same_structure<const NX: usize, const NU: usize>(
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

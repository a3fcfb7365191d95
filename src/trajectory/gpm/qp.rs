//! The QP backend: each SCP subproblem handed to Clarabel, built once on the first
//! iteration (fixed sparsity pattern, explicit zeros kept, presolve off) and then only
//! updated.

#![allow(clippy::needless_range_loop)]

use super::*;

impl Qp {
    /// ½ δᵀPδ + qᵀδ with P given by its upper triangle.
    pub(super) fn objective(&self, d: &[f64]) -> f64 {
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

impl<const NX: usize, const NU: usize> Gpm<NX, NU> {
    /// Assemble the subproblem at z̄ in deviation form (variables δ = z − z̄_ext, with z̄_ext the
    /// iterate with virtual controls and slacks at zero) and hand it to Clarabel. Deviation
    /// form keeps the large constant −w_tr‖z̄‖² out of the objective, whose relative accuracy
    /// would otherwise swamp the predicted reductions of late iterations.
    pub(super) fn update_qp<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        x: &Iterate<NX, NU>,
        weights: &Weights,
    ) -> Result<(), GpmError> {
        let bounds: Vec<(f64, f64)> = (0..self.np).map(|p| problem.path_bounds(p)).collect();
        let mut qp = match self.qp.take() {
            Some(qp) => qp,
            None => self.pattern(problem, &bounds, x, weights),
        };
        let (mut b, mut q) = (Vec::new(), Vec::new());
        let mut fill = Fill {
            slot: &mut qp.a.slot,
            next: 0,
        };
        let mut path_rows = Vec::new();
        self.assemble_a(&bounds, &x.z, &x.nodes, &mut fill, &mut b, &mut path_rows);
        qp.a.scatter();
        let mut fill = Fill {
            slot: &mut qp.p.slot,
            next: 0,
        };
        self.assemble_p(problem, x, weights, &mut fill, &mut q);
        qp.p.scatter();
        self.deviation_form(&qp, &x.z, &mut b, &mut q);
        qp.q = q;
        qp.b = b;
        let handed = self.hand_to_clarabel(&mut qp);
        self.qp = Some(qp);
        handed
    }

    /// The subproblem's fixed structure, from the first iterate: the sparsity patterns of A
    /// and P (explicit zeros kept), the row counts of each cone, the path constraints' rows.
    fn pattern<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        bounds: &[(f64, f64)],
        x: &Iterate<NX, NU>,
        weights: &Weights,
    ) -> Qp {
        let (mut b, mut q) = (Vec::new(), Vec::new());
        let mut pa = Pattern::default();
        let mut path_rows = Vec::new();
        let rows = self.assemble_a(bounds, &x.z, &x.nodes, &mut pa, &mut b, &mut path_rows);
        self.path_rows = path_rows;
        let fixed = |bc: &[Boundary; NX]| {
            bc.iter()
                .filter(|b| matches!(b, Boundary::Fixed(_)))
                .count()
        };
        self.n_eq = self.n_dyn
            + fixed(&self.spec.initial)
            + fixed(&self.spec.terminal)
            + usize::from(matches!(self.spec.final_time, FinalTime::Fixed(_)));
        self.n_ineq = rows - self.n_eq;
        let (a_csc, a_map) = pa.compress(rows, self.n_var);
        let mut pp = Pattern::default();
        self.assemble_p(problem, x, weights, &mut pp, &mut q);
        let (p_csc, p_map) = pp.compress(self.n_var, self.n_var);
        self.notify(ScpEvent::QpStructure {
            variables: self.n_var,
            rows,
            equalities: self.n_eq,
            a_nonzeros: a_csc.rowval.len(),
            p_nonzeros: p_csc.rowval.len(),
        });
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

    /// b ← b − A z̄_ext, q ← q + P z̄_ext: the subproblem in the step δ.
    fn deviation_form(&self, qp: &Qp, z: &[f64], b: &mut [f64], q: &mut [f64]) {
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
    }

    /// Build Clarabel's solver on the first subproblem `qp` (presolve off, explicit zeros kept,
    /// the settings' tolerances), update its data in place on every later one.
    fn hand_to_clarabel(&self, qp: &mut Qp) -> Result<(), GpmError> {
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
                let solver = DefaultSolver::new(&p_mat, &qp.q, &a_mat, &qp.b, &cones, settings)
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
                upd(solver.update_q(&qp.q))?;
                upd(solver.update_b(&qp.b))?;
            }
        }
        Ok(())
    }
}

fn with_values(m: &CscMatrix<f64>, v: &[f64]) -> CscMatrix<f64> {
    CscMatrix::new(m.m, m.n, m.colptr.clone(), m.rowval.clone(), v.to_vec())
}

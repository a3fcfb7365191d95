//! The QP backend: each SCP subproblem handed to its solver (Clarabel, or the interior-point
//! method of `trajectory::ipm` in the segment order of `ordering.rs`), built once on the first
//! iteration (fixed sparsity pattern, explicit zeros kept, Clarabel's presolve off) and then
//! only updated.

#![allow(clippy::needless_range_loop)]

use super::*;
use crate::trajectory::ipm::{IpmSettings, IpmStatus, QpData, QpIpm, Start};
use crate::trajectory::sparse::{csc_mul_sub, symmetric_upper_mul_add};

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
        let handed = self.hand_to_solver(&mut qp);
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
        csc_mul_sub(&a.colptr, &a.rowval, &qp.a.nz, &zx, b);
        let p = &qp.p_csc;
        symmetric_upper_mul_add(&p.colptr, &p.rowval, &qp.p.nz, &zx, q);
    }

    /// Build the subproblem's solver on the first subproblem `qp` (the settings' choice and
    /// tolerances; Clarabel with presolve off and explicit zeros kept), update its data in
    /// place on every later one.
    fn hand_to_solver(&self, qp: &mut Qp) -> Result<(), GpmError> {
        match qp.solver.as_mut() {
            None => {
                let backend = match self.settings.qp_solver {
                    QpSolver::Clarabel => Backend::Clarabel(Box::new(self.clarabel_for(qp)?)),
                    QpSolver::SegmentOrdered => {
                        let (a, p) = (qp.a_matrix(), qp.p_matrix());
                        let data = QpData {
                            p: &p,
                            q: &qp.q,
                            a: &a,
                            b: &qp.b,
                        };
                        let order = self.segment_order(&a, &p);
                        let ipm = QpIpm::new(&data, self.n_eq, Some(order), self.ipm_settings())
                            .map_err(|e| GpmError::Solver(e.to_string()))?;
                        Backend::SegmentOrdered(Box::new(SegmentOrdered {
                            ipm,
                            cones: self.cones(),
                            rescue_settings: self.clarabel_settings(),
                            rescue: None,
                            last: None,
                            n_core: self.n_core,
                        }))
                    }
                };
                qp.solver = Some(backend);
            }
            Some(Backend::Clarabel(solver)) => {
                let upd = |r: Result<
                    (),
                    clarabel::solver::implementations::default::DataUpdateError,
                >| { r.map_err(|e| GpmError::Solver(format!("{e:?}"))) };
                upd(solver.update_A(&qp.a.nz))?;
                upd(solver.update_P(&qp.p.nz))?;
                upd(solver.update_q(&qp.q))?;
                upd(solver.update_b(&qp.b))?;
            }
            // The interior-point method reads the data at each solve.
            Some(Backend::SegmentOrdered(_)) => {}
        }
        Ok(())
    }

    /// Clarabel on the first subproblem `qp`.
    fn clarabel_for(&self, qp: &Qp) -> Result<DefaultSolver<f64>, GpmError> {
        let cones = self.cones();
        DefaultSolver::new(
            &qp.p_matrix(),
            &qp.q,
            &qp.a_matrix(),
            &qp.b,
            &cones,
            self.clarabel_settings(),
        )
        .map_err(|e| GpmError::Solver(format!("{e:?}")))
    }

    /// The subproblem's cones: its equalities, then its inequalities.
    fn cones(&self) -> [SupportedConeT<f64>; 2] {
        [
            SupportedConeT::ZeroConeT(self.n_eq),
            SupportedConeT::NonnegativeConeT(self.n_ineq),
        ]
    }

    /// Clarabel's settings: presolve off, explicit zeros kept, the SCP settings' tolerances.
    fn clarabel_settings(&self) -> DefaultSettings<f64> {
        DefaultSettings {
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
        }
    }

    /// The interior-point method's settings: Clarabel's tolerances and limits as set.
    fn ipm_settings(&self) -> IpmSettings {
        let s = &self.settings;
        IpmSettings {
            max_iterations: s.qp_max_iterations,
            tol_feas: s.qp_tolerance,
            tol_gap_abs: s.qp_tolerance,
            tol_gap_rel: s.qp_tolerance,
            refinement_tolerance: s.qp_refinement_tolerance,
            ..IpmSettings::default()
        }
    }
}

/// The least equilibrated slack and multiplier of an inequality row when a subproblem starts
/// from the last one's solution. Measured on the 49 replans of `replan_problems.jsonl`
/// (docs/trajectory.md, "Starting each subproblem where the last one ended"): 1e-3 lets a few
/// products start so far below the rest that the first steps stall (one replan 0.8 s), 3e-2
/// and 1e-1 give away part of the start's head start.
const WARM_FLOOR: f64 = 1e-2;

/// The same for a stage's first subproblem, which starts from the stage's seed with
/// multipliers 1: the seed is near the optimum and Mehrotra's least-squares point is not (it
/// takes the ℓ1 weights, up to 1e4, into the multipliers and starts ten orders of magnitude
/// from the optimum's gap).
const COLD_FLOOR: f64 = 1.0;

/// The planner's interior-point method, and Clarabel for a subproblem it does not solve: its
/// factorization can fail where W = S Z⁻¹ spans too many orders of magnitude (one replan of
/// a lost flight in the 1000-run campaign), and Clarabel then solves that subproblem alone.
pub(super) struct SegmentOrdered {
    ipm: QpIpm,
    cones: [SupportedConeT<f64>; 2],
    rescue_settings: DefaultSettings<f64>,
    /// Clarabel's solve of the last subproblem, when it was Clarabel's.
    rescue: Option<DefaultSolver<f64>>,
    /// The last subproblem the method solved: its step and multipliers.
    last: Option<(Vec<f64>, Vec<f64>)>,
    /// Variables of the iterate proper; the rest (virtual controls, slacks) are absolute.
    n_core: usize,
}

impl SegmentOrdered {
    /// Where the next subproblem starts. After a solved one: its virtual controls and slacks
    /// (in deviation form they are values, not steps) with a zero step of the iterate proper,
    /// and its multipliers. The next subproblem is linearized at the accepted point or is the
    /// same one with a heavier trust weight, so both are close to its solution.
    fn start(&mut self, n: usize, m: usize) -> (Vec<f64>, Vec<f64>, f64) {
        match self.last.take() {
            Some((mut x, z)) => {
                x[..self.n_core].iter_mut().for_each(|v| *v = 0.0);
                (x, z, WARM_FLOOR)
            }
            None => (vec![0.0; n], vec![0.0; m], COLD_FLOOR),
        }
    }

    fn solve(&mut self, data: &QpData) -> QpOutcome {
        self.rescue = None;
        let (x, z, floor) = self.start(data.a.n, data.a.m);
        let status = self
            .ipm
            .solve_from(
                data,
                Start::Given {
                    x: &x,
                    z: &z,
                    floor,
                },
            )
            .unwrap_or(IpmStatus::NumericalError);
        if status == IpmStatus::Solved {
            self.last = Some((self.ipm.x.clone(), self.ipm.z.clone()));
            return QpOutcome {
                solved: true,
                infeasible: false,
                label: format!("interior-point status {status:?}"),
                iterations: self.ipm.iterations,
            };
        }
        let built = DefaultSolver::new(
            data.p,
            data.q,
            data.a,
            data.b,
            &self.cones,
            self.rescue_settings.clone(),
        );
        let Ok(mut solver) = built else {
            return QpOutcome {
                solved: false,
                infeasible: false,
                label: format!("interior-point status {status:?}, and Clarabel refused it"),
                iterations: self.ipm.iterations,
            };
        };
        solver.solve();
        let mut out = clarabel_outcome(&solver);
        out.label = format!("interior-point status {status:?}, then {}", out.label);
        out.iterations += self.ipm.iterations;
        self.rescue = Some(solver);
        out
    }

    fn x(&self) -> &[f64] {
        self.rescue.as_ref().map_or(&self.ipm.x, |s| &s.solution.x)
    }

    fn z(&self) -> &[f64] {
        self.rescue.as_ref().map_or(&self.ipm.z, |s| &s.solution.z)
    }
}

/// How Clarabel's solve ended.
fn clarabel_outcome(solver: &DefaultSolver<f64>) -> QpOutcome {
    let status = solver.solution.status;
    QpOutcome {
        solved: matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved),
        infeasible: matches!(
            status,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
        ),
        label: format!("Clarabel status {status:?}"),
        iterations: solver.info.iterations,
    }
}

/// How a subproblem's solve ended.
pub(super) struct QpOutcome {
    /// Solved to the tolerances.
    pub solved: bool,
    /// The solver called the subproblem primal infeasible.
    pub infeasible: bool,
    /// The solver's own word for how it ended.
    pub label: String,
    /// Interior-point iterations.
    pub iterations: u32,
}

impl Qp {
    fn a_matrix(&self) -> CscMatrix<f64> {
        with_values(&self.a_csc, &self.a.nz)
    }

    fn p_matrix(&self) -> CscMatrix<f64> {
        with_values(&self.p_csc, &self.p.nz)
    }

    /// Solve the subproblem last handed to the solver.
    pub(super) fn solve(&mut self) -> QpOutcome {
        match self.solver.as_mut().expect("built by update_qp") {
            Backend::Clarabel(solver) => {
                solver.solve();
                clarabel_outcome(solver)
            }
            Backend::SegmentOrdered(own) => {
                let (a, p) = (
                    with_values(&self.a_csc, &self.a.nz),
                    with_values(&self.p_csc, &self.p.nz),
                );
                let data = QpData {
                    p: &p,
                    q: &self.q,
                    a: &a,
                    b: &self.b,
                };
                own.solve(&data)
            }
        }
    }

    /// The last solve's step δ.
    pub(super) fn x(&self) -> &[f64] {
        match self.solver.as_ref().expect("built by update_qp") {
            Backend::Clarabel(s) => &s.solution.x,
            Backend::SegmentOrdered(s) => s.x(),
        }
    }

    /// The last solve's multipliers, one per row.
    pub(super) fn z(&self) -> &[f64] {
        match self.solver.as_ref().expect("built by update_qp") {
            Backend::Clarabel(s) => &s.solution.z,
            Backend::SegmentOrdered(s) => s.z(),
        }
    }

    /// A new right-hand side b for the next solve.
    pub(super) fn update_b(&mut self, b: Vec<f64>) -> Result<(), GpmError> {
        if let Some(Backend::Clarabel(solver)) = self.solver.as_mut() {
            solver
                .update_b(&b)
                .map_err(|e| GpmError::Solver(format!("{e:?}")))?;
        }
        self.b = b;
        Ok(())
    }
}

fn with_values(m: &CscMatrix<f64>, v: &[f64]) -> CscMatrix<f64> {
    CscMatrix::new(m.m, m.n, m.colptr.clone(), m.rowval.clone(), v.to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::ipm::tests::{Problem, as_data, tight};

    /// min ½‖x‖² + qᵀx over x₀ + x₁ + x₂ = 1, x ≥ 0: P, q, A, b with the equality row first.
    fn simplex_qp() -> Problem {
        let p = CscMatrix::new(3, 3, vec![0, 1, 2, 3], vec![0, 1, 2], vec![1.0; 3]);
        let q = vec![-1.0, 2.0, -3.0];
        // Rows: the sum, then −x_i ≤ 0.
        let a = CscMatrix::new(
            4,
            3,
            vec![0, 2, 4, 6],
            vec![0, 1, 0, 2, 0, 3],
            vec![1.0, -1.0, 1.0, -1.0, 1.0, -1.0],
        );
        (p, q, a, vec![1.0, 0.0, 0.0, 0.0])
    }

    /// A subproblem the interior-point method does not solve (here it may take one iteration
    /// only) is solved by Clarabel, and the step and multipliers read are Clarabel's; the
    /// next subproblem starts cold, from no solution of the method's.
    #[test]
    fn a_subproblem_the_method_does_not_solve_is_solved_by_clarabel() {
        let qp = simplex_qp();
        let (p, q, a, b) = &qp;
        let data = as_data(&qp);
        let one_iteration = IpmSettings {
            max_iterations: 1,
            ..IpmSettings::default()
        };
        let cones = [
            SupportedConeT::ZeroConeT(1),
            SupportedConeT::NonnegativeConeT(3),
        ];
        let rescue_settings = DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        };
        let mut own = SegmentOrdered {
            ipm: QpIpm::new(&data, 1, None, one_iteration).unwrap(),
            cones: cones.clone(),
            rescue_settings: rescue_settings.clone(),
            rescue: None,
            last: None,
            n_core: 3,
        };
        let out = own.solve(&data);
        assert!(out.solved, "{}", out.label);
        assert!(out.label.contains("Clarabel"), "{}", out.label);
        assert!(own.last.is_none());
        // The optimum: x_i = max(0, −q_i − ν) with the equality's multiplier ν = 2.
        let x = own.x();
        for (i, want) in [0.0, 0.0, 1.0].iter().enumerate() {
            assert!((x[i] - want).abs() < 1e-6, "x {x:?}");
        }
        let mut direct = DefaultSolver::new(p, q, a, b, &cones, rescue_settings).unwrap();
        direct.solve();
        assert_eq!(own.z(), &direct.solution.z[..]);
    }

    /// After a solved subproblem the next one starts from its solution and ends at the same
    /// point as a cold start, in fewer iterations.
    #[test]
    fn a_subproblem_after_a_solved_one_starts_from_its_solution() {
        let qp = simplex_qp();
        let data = as_data(&qp);
        let mut own = SegmentOrdered {
            ipm: QpIpm::new(&data, 1, None, tight()).unwrap(),
            cones: [
                SupportedConeT::ZeroConeT(1),
                SupportedConeT::NonnegativeConeT(3),
            ],
            rescue_settings: DefaultSettings::default(),
            rescue: None,
            last: None,
            // No step to zero: the same subproblem again starts at its own solution.
            n_core: 0,
        };
        let cold = own.solve(&data);
        assert!(cold.solved && own.last.is_some(), "{}", cold.label);
        let x_cold = own.x().to_vec();
        let warm = own.solve(&data);
        assert!(warm.solved, "{}", warm.label);
        let dx = own
            .x()
            .iter()
            .zip(&x_cold)
            .fold(0.0f64, |m, (u, v)| m.max((u - v).abs()));
        assert!(dx < 1e-8, "x differs by {dx:e}");
        assert!(
            warm.iterations < cold.iterations,
            "{} iterations warm, {} cold",
            warm.iterations,
            cold.iterations
        );
    }
}

//! The sequential convex programming method: the iteration (subproblem, merit, trust
//! region, second-order correction, stopping rules) and the solution it returns.

#![allow(clippy::needless_range_loop)]

use super::*;

impl<const NX: usize, const NU: usize> Gpm<NX, NU> {
    /// Solve from `guess`. `spec` may differ from the one given to [`Gpm::new`] in values
    /// (boundary values, bounds, final-time bounds) but not in structure (which components are
    /// fixed, bounded or free, which bounds are finite, fixed or free final time).
    ///
    /// Each iteration: the subproblem at the iterate, the trial step it proposes, its
    /// second-order correction, the acceptance test, then either the trust region shrunk
    /// (rejected) or the weights adapted and the stopping rules asked (accepted).
    pub fn solve<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        spec: &ProblemSpec<NX, NU>,
        guess: &InitialGuess<NX, NU>,
    ) -> Result<Solution<NX, NU>, GpmError> {
        let start = Instant::now();
        self.prepare(problem, spec)?;
        let mut w = Weights::new(&self.settings, self.n_vc);
        let mut run = Progress::default();
        let mut x = self.evaluate(problem, self.initial_point(guess), &w);
        let mut end = End {
            status: Status::IterationLimit,
            message: format!(
                "no convergence within {} iterations",
                self.settings.max_iterations
            ),
        };
        for it in 0..self.settings.max_iterations {
            if let Some(e) = self.interrupt(it, start, &x) {
                end = e;
                break;
            }
            let sub = match self.subproblem(problem, it, &x, &w)? {
                Ok(sub) => sub,
                Err(e) => {
                    end = e;
                    break;
                }
            };
            let mut trial = self.trial(problem, it, &x, &sub, &w);
            self.correct(problem, &x, &sub, &mut trial, &w)?;
            trial.step = self.step_length(&x, &trial.point);
            let accepted = self.judge(it, &x, &trial);
            run.history.push(self.log(&trial, &sub, &w, accepted));
            if !accepted {
                if let Some(e) = self.reject(&mut w) {
                    end = e;
                    break;
                }
                continue;
            }
            let ratio = trial.ratio;
            x = std::mem::replace(&mut trial.point, x);
            self.adapt(problem, &mut x, &mut w, ratio);
            if let Some(e) = self.terminate(problem, &mut x, &mut w, &mut run, &trial) {
                end = e;
                break;
            }
        }
        let cost = self.cost(&x.z, &x.nodes, &x.bnd);
        let (defect, path_viol) = (x.defect, x.path_viol);
        Ok(self.solution(
            x.z,
            &x.nodes,
            end.status,
            end.message,
            cost,
            run.history,
            defect,
            path_viol,
            start.elapsed().as_secs_f64(),
        ))
    }

    /// The guess itself as a solution that ended with `status` and `message`, no iteration
    /// taken: the answer of a stage that is not run because an earlier one already showed
    /// the problem out of reach (its defects and path violations are the guess's).
    pub fn unsolved<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        spec: &ProblemSpec<NX, NU>,
        guess: &InitialGuess<NX, NU>,
        status: Status,
        message: String,
    ) -> Result<Solution<NX, NU>, GpmError> {
        let start = Instant::now();
        self.prepare(problem, spec)?;
        let z = self.initial_point(guess);
        let nodes = self.eval_nodes(problem, &z);
        let bnd = self.eval_boundary(problem, &z);
        let (defect, _) = self.defects(&z, &nodes, &[]);
        let (path_viol, _) = self.path_violation(problem, &nodes);
        let cost = self.cost(&z, &nodes, &bnd);
        Ok(self.solution(
            z,
            &nodes,
            status,
            message,
            cost,
            Vec::new(),
            defect,
            path_viol,
            start.elapsed().as_secs_f64(),
        ))
    }

    /// Check `spec` and `problem` against the structure this transcription was built for.
    fn prepare<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        spec: &ProblemSpec<NX, NU>,
    ) -> Result<(), GpmError> {
        check_spec(spec)?;
        if !same_structure(&self.spec, spec) {
            return Err(GpmError::Spec(
                "the problem's structure differs from the one this transcription was built for"
                    .into(),
            ));
        }
        if self.np != problem.path_count()
            || self.nlr != problem.lagrange_residual_count()
            || self.nmr != problem.mayer_residual_count()
        {
            return Err(GpmError::Spec(
                "the problem's function counts changed".into(),
            ));
        }
        self.spec = spec.clone();
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn solution(
        &self,
        z: Vec<f64>,
        nodes: &[NodeEval<NX, NU>],
        status: Status,
        message: String,
        cost: f64,
        history: Vec<IterationLog>,
        defect: f64,
        path_viol: f64,
        wall_s: f64,
    ) -> Solution<NX, NU> {
        let tf = self.tf_of(&z);
        let t0 = self.spec.t0_s;
        Solution {
            status,
            message,
            cost,
            iterations: history.len(),
            wall_s,
            max_defect: defect,
            max_path_violation: path_viol,
            t0_s: t0,
            tf_s: tf,
            boundary_times_s: self
                .mesh
                .breaks
                .iter()
                .map(|s| t0 + s * (tf - t0))
                .collect(),
            boundary_states: (0..=self.n_seg).map(|k| self.b_of(&z, k)).collect(),
            node_times_s: nodes.iter().map(|n| n.t).collect(),
            node_states: nodes.iter().map(|n| n.x).collect(),
            node_controls: nodes.iter().map(|n| n.u).collect(),
            history,
            state_scale: self.sx,
            control_scale: self.su,
            segs: self.segs.clone(),
        }
    }

    /// Merit: scaled cost plus the ℓ1 penalties of dynamics defects and path violations
    /// (`viol_sum` is the weighted penalty of [`Self::path_violation`]).
    pub(super) fn merit(
        &self,
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        b: &BoundaryEval<NX>,
        defect_sum: f64,
        viol_sum: f64,
    ) -> f64 {
        self.cost(z, nodes, b) / self.spec.cost_scale + defect_sum + viol_sum
    }

    /// Re-solve the last subproblem with its constraints shifted by the second-order
    /// residuals at the trial point z̄ + δ; returns the corrected trial point.
    pub(super) fn second_order_correction(
        &mut self,
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        delta: &[f64],
        z_trial: &[f64],
        nodes_trial: &[NodeEval<NX, NU>],
    ) -> Result<Option<Vec<f64>>, GpmError> {
        let d0 = self.defect_rows(z, nodes);
        let d1 = self.defect_rows(z_trial, nodes_trial);
        let mut qp = self.qp.take().expect("built");
        // A·δ over the core variables only (virtual controls and slacks excluded).
        let a = &qp.a_csc;
        let mut ad = vec![0.0; a.m];
        for c in 0..self.n_core {
            if delta[c] != 0.0 {
                for k in a.colptr[c]..a.colptr[c + 1] {
                    ad[a.rowval[k]] += qp.a.nz[k] * delta[c];
                }
            }
        }
        let mut b = qp.b.clone();
        for r in 0..self.n_dyn {
            b[r] -= d1[r] - d0[r] - ad[r];
        }
        for g in 0..self.n_nodes {
            for p in 0..self.np {
                let (up, lo) = self.path_rows[g * self.np + p];
                let lin = match (up, lo) {
                    (Some(r), _) => ad[r],
                    (None, Some(r)) => -ad[r],
                    (None, None) => continue,
                };
                let r2 = nodes_trial[g].g[p] - nodes[g].g[p] - lin;
                if let Some(r) = up {
                    b[r] -= r2;
                }
                if let Some(r) = lo {
                    b[r] += r2;
                }
            }
        }
        let out = match qp.update_b(b) {
            Ok(()) => {
                let end = qp.solve();
                if end.solved {
                    let x = qp.x();
                    Some(
                        (0..self.n_var)
                            .map(|i| if i < self.n_core { z[i] + x[i] } else { x[i] })
                            .collect(),
                    )
                } else {
                    None
                }
            }
            Err(e) => {
                self.qp = Some(qp);
                return Err(e);
            }
        };
        self.qp = Some(qp);
        Ok(out)
    }
}

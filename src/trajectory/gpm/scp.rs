//! The sequential convex programming method: the iteration (subproblem, merit, trust
//! region, second-order correction, stopping rules) and the solution it returns.

#![allow(clippy::needless_range_loop)]

use super::*;

impl<const NX: usize, const NU: usize> Gpm<NX, NU> {
    /// Solve from `guess`. `spec` may differ from the one given to [`Gpm::new`] in values
    /// (boundary values, bounds, final-time bounds) but not in structure (which components are
    /// fixed, bounded or free, which bounds are finite, fixed or free final time).
    pub fn solve<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        spec: &ProblemSpec<NX, NU>,
        guess: &InitialGuess<NX, NU>,
    ) -> Result<Solution<NX, NU>, GpmError> {
        let start = Instant::now();
        self.prepare(problem, spec, guess)?;

        let mut z = self.initial_point(guess);
        let mut nodes = self.eval_nodes(problem, &z);
        let mut bnd = self.eval_boundary(problem, &z);
        let (mut defect, defect_sum) = self.defects(&z, &nodes);
        let (mut path_viol, viol_sum) = self.path_violation(problem, &nodes);
        let mut merit = self.merit(&z, &nodes, &bnd, defect_sum, viol_sum);
        let mut history = Vec::new();
        let mut status = Status::IterationLimit;
        let mut message = format!(
            "no convergence within {} iterations",
            self.settings.max_iterations
        );
        self.trust_weight = self.settings.trust_weight;
        self.duals = None;
        self.row_penalty = vec![self.settings.virtual_control_weight; self.n_vc];
        let mut accepted_merits: Vec<f64> = Vec::new();
        // The merit itself at each accepted iterate (the stall test of infeasible solves).
        let mut merit_history: Vec<f64> = Vec::new();
        let tol = self.settings;
        // The exact-penalty weights' floor and cap, raised by each escalation.
        let mut penalty_floor = tol
            .min_virtual_control_weight
            .min(tol.virtual_control_weight);
        let mut penalty_cap = tol.virtual_control_weight;
        let mut escalations = 0;
        for it in 0..self.settings.max_iterations {
            if start.elapsed().as_secs_f64() > self.settings.time_limit_s {
                status = Status::TimeLimit;
                message = format!(
                    "wall-time budget of {:.1} s spent after {it} iterations",
                    self.settings.time_limit_s
                );
                break;
            }
            if !z.iter().all(|v| v.is_finite()) || !merit.is_finite() {
                status = Status::NumericalFailure;
                message = format!("non-finite iterate at iteration {it}");
                break;
            }
            self.update_qp(problem, &z, &nodes, &bnd)?;
            let t_qp = Instant::now();
            let qp = self.qp.as_mut().expect("built above");
            let solver = qp.solver.as_mut().expect("built above");
            solver.solve();
            let qp_wall = t_qp.elapsed().as_secs_f64();
            let qp_status = solver.solution.status;
            let qp_iters = solver.info.iterations;
            if !matches!(qp_status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
                status = if matches!(
                    qp_status,
                    SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                ) {
                    Status::Infeasible
                } else {
                    Status::NumericalFailure
                };
                message = format!("subproblem {it} ended with Clarabel status {qp_status:?}");
                break;
            }
            let delta: Vec<f64> = solver.solution.x.clone();
            let z_new: Vec<f64> = (0..self.n_var)
                .map(|i| {
                    if i < self.n_core {
                        z[i] + delta[i]
                    } else {
                        delta[i]
                    }
                })
                .collect();
            // Model merit at the subproblem's solution: J(z̄) plus the change of the QP
            // objective, less the trust-region penalty (which is not part of the merit).
            let step_sq: f64 = delta[..self.n_core].iter().map(|d| d * d).sum();
            let dq = qp.objective(&delta);
            let model = self.cost(&z, &nodes, &bnd) / self.spec.cost_scale + dq
                - self.trust_weight * step_sq;
            let vc: f64 = (0..2 * self.n_vc)
                .map(|r| z_new[self.n_core + r].abs())
                .sum();
            let mut z_new = z_new;
            let mut nodes_new = self.eval_nodes(problem, &z_new);
            let mut bnd_new = self.eval_boundary(problem, &z_new);
            let (mut d_new, dsum_new) = self.defects(&z_new, &nodes_new);
            let (mut v_new, vsum_new) = self.path_violation(problem, &nodes_new);
            let mut merit_new = self.merit(&z_new, &nodes_new, &bnd_new, dsum_new, vsum_new);
            let predicted = merit - model;
            let trust_term = self.trust_weight * step_sq;
            self.notify(ScpEvent::Trial {
                iteration: it,
                merit,
                model,
                trial_merit: merit_new,
                qp_objective: dq,
                trust_term,
            });
            let mut actual = merit - merit_new;
            let mut ratio = if predicted > 0.0 {
                actual / predicted
            } else {
                f64::NAN
            };
            // Second-order correction against the Maratos effect: when the curvature of the
            // constraints spoils the step, re-solve with the constraints shifted by their
            // second-order residual at the trial point (same matrices, new b).
            if predicted > 0.0
                && (ratio.is_nan() || ratio < tol.soc_ratio)
                && self.settings.second_order_correction
            {
                let z_soc = self.second_order_correction(&z, &nodes, &delta, &z_new, &nodes_new)?;
                if let Some(z_soc) = z_soc {
                    let n_soc = self.eval_nodes(problem, &z_soc);
                    let b_soc = self.eval_boundary(problem, &z_soc);
                    let (d_soc, ds_soc) = self.defects(&z_soc, &n_soc);
                    let (v_soc, vs_soc) = self.path_violation(problem, &n_soc);
                    let m_soc = self.merit(&z_soc, &n_soc, &b_soc, ds_soc, vs_soc);
                    self.notify(ScpEvent::SecondOrderCorrection {
                        merit: m_soc,
                        trial_merit: merit_new,
                        defect: d_soc,
                        trial_defect: d_new,
                    });
                    if m_soc.is_finite() && m_soc < merit_new {
                        z_new = z_soc;
                        nodes_new = n_soc;
                        bnd_new = b_soc;
                        d_new = d_soc;
                        v_new = v_soc;
                        merit_new = m_soc;
                        actual = merit - merit_new;
                        ratio = actual / predicted;
                    }
                }
            }
            let step = (0..self.n_core)
                .map(|i| (z_new[i] - z[i]).abs())
                .fold(0.0, f64::max);
            // The first step is always taken: it is the one that brings the guess onto the
            // linear constraints (boundary conditions, segment end points), a move the trust
            // region cannot shorten and the merit may well dislike.
            let accept = merit_new.is_finite()
                && (it == 0
                    || ratio >= tol.accept_ratio
                    || predicted <= tol.negligible_prediction * (1.0 + merit.abs()));
            history.push(IterationLog {
                cost: self.cost(&z_new, &nodes_new, &bnd_new),
                max_defect: d_new,
                max_path_violation: v_new,
                step,
                virtual_control: vc,
                qp_iterations: qp_iters,
                qp_wall_s: qp_wall,
                trust_weight: self.trust_weight,
                ratio,
                predicted,
                accepted: accept,
            });
            if accept {
                if self.settings.exact_hessian {
                    let qp = self
                        .qp
                        .as_ref()
                        .and_then(|q| q.solver.as_ref())
                        .expect("built");
                    self.duals = Some(qp.solution.z.clone());
                    if self.observer.is_some() {
                        let y = &qp.solution.z[..self.n_vc];
                        let max_abs = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                        let sum_abs: f64 = y.iter().map(|v| v.abs()).sum();
                        self.notify(ScpEvent::Duals { max_abs, sum_abs });
                    }
                }
                z = z_new;
                nodes = nodes_new;
                bnd = bnd_new;
                defect = d_new;
                path_viol = v_new;
                merit = merit_new;
                // Exact-penalty weights per row: above each multiplier, so the merit still has
                // its minimum at the solution, but no larger, so that second-order defects of
                // rows that hardly matter do not throttle every step.
                if let Some(y) = &self.duals {
                    let (up, down) = (tol.penalty_multiplier_factor, tol.penalty_decrease_limit);
                    for r in 0..self.n_vc {
                        let target = (up * y[r].abs()).max(down * self.row_penalty[r]);
                        self.row_penalty[r] = target.clamp(penalty_floor, penalty_cap);
                    }
                    merit = self.rescored_merit(problem, &z, &nodes, &bnd);
                }
                if ratio > tol.expand_ratio {
                    self.trust_weight =
                        (self.trust_weight * tol.expand_factor).max(tol.min_trust_weight);
                } else if ratio < tol.shrink_ratio {
                    self.trust_weight *= tol.shrink_factor;
                }
            } else {
                self.trust_weight *= tol.reject_factor;
                if self.trust_weight > tol.max_trust_weight {
                    status = Status::NumericalFailure;
                    message = "the trust region collapsed: no step improves the merit".into();
                    break;
                }
                continue;
            }
            let feasible = defect <= tol.defect_tolerance && path_viol <= tol.path_tolerance;
            let watched = if tol.regularization_residuals {
                self.primary_cost(&z, &nodes, &bnd) / self.spec.cost_scale
                    + self.recovery_penalty(problem, &nodes)
            } else {
                merit
            };
            accepted_merits.push(watched);
            merit_history.push(merit);
            let n_acc = accepted_merits.len();
            let stalled = n_acc > tol.stall_window
                && (accepted_merits[n_acc - 1 - tol.stall_window] - watched).abs()
                    <= tol.cost_tolerance * (1.0 + watched.abs());
            if feasible && stalled {
                status = Status::Converged;
                message.clear();
                break;
            }
            // Not converging: infeasible, and the merit (all of it: the penalties measure the
            // infeasibility) flat over the last half of `stall_after` accepted iterations.
            let n_m = merit_history.len();
            let span = tol.stall_after.div_ceil(2);
            if !feasible
                && tol.stall_after > 0
                && n_m >= tol.stall_after
                && merit_history[n_m - 1 - span] - merit
                    <= tol.stall_improvement * (1.0 + merit.abs())
            {
                if escalations < tol.penalty_escalations {
                    escalations += 1;
                    let f = tol.penalty_escalation_factor;
                    penalty_floor *= f;
                    penalty_cap *= f;
                    for w in &mut self.row_penalty {
                        *w = (*w * f).clamp(penalty_floor, penalty_cap);
                    }
                    merit = self.rescored_merit(problem, &z, &nodes, &bnd);
                    merit_history.clear();
                    accepted_merits.clear();
                    continue;
                }
                status = Status::Stalled;
                message = format!(
                    "merit flat over {span} accepted iterations with dynamics defect \
                     {defect:.3e} and path violation {path_viol:.3e}"
                );
                break;
            }
            // A small step or a vanishing predicted reduction means stationarity only while the
            // trust region is not what holds the step back.
            let loose = self.trust_weight <= tol.loose_trust_factor * tol.trust_weight;
            let still = loose
                && (step <= tol.step_tolerance
                    || predicted <= tol.stationary_prediction * (1.0 + merit.abs()));
            if still {
                if feasible {
                    status = Status::Converged;
                    message.clear();
                } else {
                    status = Status::Infeasible;
                    message = format!(
                        "iterates stopped moving with dynamics defect {defect:.3e} and path \
                         violation {path_viol:.3e}"
                    );
                }
                break;
            }
        }
        let cost = self.cost(&z, &nodes, &bnd);
        Ok(self.solution(
            z,
            &nodes,
            status,
            message,
            cost,
            history,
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
        self.prepare(problem, spec, guess)?;
        let z = self.initial_point(guess);
        let nodes = self.eval_nodes(problem, &z);
        let bnd = self.eval_boundary(problem, &z);
        let (defect, _) = self.defects(&z, &nodes);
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

    /// Check `spec` against this transcription and, on the first solve, probe the problem's
    /// structure (its function counts, which terms it has, the scales of unbounded
    /// components, the sparsity masks) at the guess.
    fn prepare<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        spec: &ProblemSpec<NX, NU>,
        guess: &InitialGuess<NX, NU>,
    ) -> Result<(), GpmError> {
        check_spec(spec)?;
        if !same_structure(&self.spec, spec) {
            return Err(GpmError::Spec(
                "the problem's structure differs from the one this transcription was built for"
                    .into(),
            ));
        }
        self.spec = spec.clone();
        if self.masks.is_none() {
            self.np = problem.path_count();
            self.nlr = problem.lagrange_residual_count();
            self.nmr = problem.mayer_residual_count();
            // A problem has a term or has not; asked once, at the guess's first point.
            let (x0g, u0g, t0g) = (
                guess.states.first().copied().unwrap_or([0.0; NX]),
                guess.controls.first().copied().unwrap_or([0.0; NU]),
                guess.times_s.first().copied().unwrap_or(spec.t0_s),
            );
            let xfg = guess.states.last().copied().unwrap_or(x0g);
            let tfg = guess.times_s.last().copied().unwrap_or(t0g);
            self.has_lagrange = problem.lagrange(&x0g, &u0g, t0g).is_some();
            self.has_mayer = problem.mayer(&x0g, &xfg, tfg).is_some();
            // A component without finite bounds or a given scale is scaled by the guess: a
            // problem posed in feet or in millimetres must not meet the QP solver at scale 1.
            let bx = &spec.state_bounds;
            for i in 0..NX {
                if spec.state_scale.is_none() && !bounded(bx.lower[i], bx.upper[i]) {
                    (self.sx[i], self.cx[i]) = guess_scale(guess.states.iter().map(|x| x[i]));
                }
            }
            let bu = &spec.control_bounds;
            for l in 0..NU {
                if spec.control_scale.is_none() && !bounded(bu.lower[l], bu.upper[l]) {
                    (self.su[l], self.cu[l]) = guess_scale(guess.controls.iter().map(|u| u[l]));
                }
            }
            self.masks = Some(self.detect(problem, guess));
            self.hess_vars = if self.settings.exact_hessian {
                self.detect_hessian(problem, guess)
            } else {
                Vec::new()
            };
        } else if self.np != problem.path_count()
            || self.nlr != problem.lagrange_residual_count()
            || self.nmr != problem.mayer_residual_count()
        {
            return Err(GpmError::Spec(
                "the problem's function counts changed".into(),
            ));
        }
        self.n_var = self.n_core + 2 * self.n_vc + self.np * self.n_nodes;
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

    /// The merit at an accepted iterate under the present row penalties, which an accepted
    /// step's penalty update or an escalation has just changed.
    fn rescored_merit<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        z: &[f64],
        nodes: &[NodeEval<NX, NU>],
        b: &BoundaryEval<NX>,
    ) -> f64 {
        let (_, defect_sum) = self.defects(z, nodes);
        let (_, viol_sum) = self.path_violation(problem, nodes);
        self.merit(z, nodes, b, defect_sum, viol_sum)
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
        let solver = qp.solver.as_mut().expect("built");
        let res = solver
            .update_b(&b)
            .map_err(|e| GpmError::Solver(format!("{e:?}")));
        let out = match res {
            Ok(()) => {
                solver.solve();
                if matches!(
                    solver.solution.status,
                    SolverStatus::Solved | SolverStatus::AlmostSolved
                ) {
                    let x = &solver.solution.x;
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

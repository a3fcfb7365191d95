//! The state of one SCP solve and the steps of its iteration: an evaluated iterate, the
//! weights its subproblems are built with, the subproblem, the trial step, the second-order
//! correction, the acceptance test, the adaptation of the weights and the stopping rules.

#![allow(clippy::needless_range_loop)]

use super::*;

/// One evaluated point: everything the merit and the stopping rules read.
pub(super) struct Iterate<const NX: usize, const NU: usize> {
    /// The scaled variables (core, virtual controls, slacks).
    pub z: Vec<f64>,
    pub nodes: Vec<NodeEval<NX, NU>>,
    pub bnd: BoundaryEval<NX>,
    /// Largest scaled dynamics defect.
    pub defect: f64,
    /// Largest path violation outside the recovery window.
    pub path_viol: f64,
    /// Scaled cost plus the ℓ1 penalties of defects and path violations.
    pub merit: f64,
}

/// The weights a solve builds its subproblems with, created per solve: the trust-region
/// weight, the exact-penalty weight of each collocation row and the multipliers of the last
/// accepted subproblem (the exact Hessian's).
pub(super) struct Weights {
    pub trust: f64,
    pub row_penalty: Vec<f64>,
    pub duals: Option<Vec<f64>>,
    /// Floor and cap of the row penalties, raised by each escalation.
    pub floor: f64,
    pub cap: f64,
    pub escalations: usize,
}

impl Weights {
    pub fn new(s: &ScpSettings, n_vc: usize) -> Self {
        Self {
            trust: s.trust_weight,
            row_penalty: vec![s.virtual_control_weight; n_vc],
            duals: None,
            floor: s.min_virtual_control_weight.min(s.virtual_control_weight),
            cap: s.virtual_control_cap,
            escalations: 0,
        }
    }
}

/// The record of a solve's accepted iterates that its stopping rules read, and its log.
#[derive(Default)]
pub(super) struct Progress {
    /// The watched merit at each accepted iterate (the convergence test of feasible solves).
    watched: Vec<f64>,
    /// The merit itself at each accepted iterate (the stall test of infeasible solves).
    merits: Vec<f64>,
    pub history: Vec<IterationLog>,
}

/// How a solve ended, and why in a sentence.
pub(super) struct End {
    pub status: Status,
    pub message: String,
}

impl End {
    fn new(status: Status, message: String) -> Self {
        Self { status, message }
    }
}

/// A solved subproblem: its step and Clarabel's account of it.
pub(super) struct Subproblem {
    pub delta: Vec<f64>,
    pub wall_s: f64,
    pub iterations: u32,
}

/// The point z̄ + δ a subproblem proposes, evaluated, and what the subproblem predicted.
pub(super) struct Trial<const NX: usize, const NU: usize> {
    pub point: Iterate<NX, NU>,
    /// Merit reduction the subproblem's model predicted.
    pub predicted: f64,
    /// Actual over predicted reduction.
    pub ratio: f64,
    /// Largest scaled step over the core variables, once the trial is final.
    pub step: f64,
    /// ℓ1 norm of the subproblem's virtual control.
    pub virtual_control: f64,
}

impl<const NX: usize, const NU: usize> Gpm<NX, NU> {
    /// Evaluate the point `z` under the present row penalties.
    pub(super) fn evaluate<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        z: Vec<f64>,
        w: &Weights,
    ) -> Iterate<NX, NU> {
        let nodes = self.eval_nodes(problem, &z);
        let bnd = self.eval_boundary(problem, &z);
        let (defect, defect_sum) = self.defects(&z, &nodes, &w.row_penalty);
        let (path_viol, viol_sum) = self.path_violation(problem, &nodes);
        let merit = self.merit(&z, &nodes, &bnd, defect_sum, viol_sum);
        Iterate {
            z,
            nodes,
            bnd,
            defect,
            path_viol,
            merit,
        }
    }

    /// The merit of `x` under the present row penalties, which an accepted step's penalty
    /// update or an escalation has just changed.
    fn rescore<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        x: &mut Iterate<NX, NU>,
        w: &Weights,
    ) {
        let (_, defect_sum) = self.defects(&x.z, &x.nodes, &w.row_penalty);
        let (_, viol_sum) = self.path_violation(problem, &x.nodes);
        x.merit = self.merit(&x.z, &x.nodes, &x.bnd, defect_sum, viol_sum);
    }

    /// Stop before iteration `it`: the wall-time budget spent, or a non-finite iterate.
    pub(super) fn interrupt(&self, it: usize, start: Instant, x: &Iterate<NX, NU>) -> Option<End> {
        let s = &self.settings;
        if start.elapsed().as_secs_f64() > s.time_limit_s {
            return Some(End::new(
                Status::TimeLimit,
                format!(
                    "wall-time budget of {:.1} s spent after {it} iterations",
                    s.time_limit_s
                ),
            ));
        }
        if !x.z.iter().all(|v| v.is_finite()) || !x.merit.is_finite() {
            return Some(End::new(
                Status::NumericalFailure,
                format!("non-finite iterate at iteration {it}"),
            ));
        }
        None
    }

    /// Build and solve the subproblem at `x`: its step, or the end of the solve when
    /// Clarabel does not solve it.
    pub(super) fn subproblem<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        it: usize,
        x: &Iterate<NX, NU>,
        w: &Weights,
    ) -> Result<Result<Subproblem, End>, GpmError> {
        self.update_qp(problem, x, w)?;
        let t_qp = Instant::now();
        let qp = self.qp.as_mut().expect("built by update_qp");
        let end = qp.solve();
        let wall_s = t_qp.elapsed().as_secs_f64();
        if !end.solved {
            let status = if end.infeasible {
                Status::Infeasible
            } else {
                Status::NumericalFailure
            };
            let message = format!("subproblem {it} ended with {}", end.label);
            return Ok(Err(End::new(status, message)));
        }
        Ok(Ok(Subproblem {
            delta: qp.x().to_vec(),
            wall_s,
            iterations: end.iterations,
        }))
    }

    /// The point `x` + δ of `sub` (virtual controls and slacks are the subproblem's own),
    /// evaluated, with the reduction the subproblem's model predicted.
    pub(super) fn trial<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        it: usize,
        x: &Iterate<NX, NU>,
        sub: &Subproblem,
        w: &Weights,
    ) -> Trial<NX, NU> {
        let delta = &sub.delta;
        let z_new: Vec<f64> = (0..self.n_var)
            .map(|i| {
                if i < self.n_core {
                    x.z[i] + delta[i]
                } else {
                    delta[i]
                }
            })
            .collect();
        // Model merit at the subproblem's solution: J(z̄) plus the change of the QP
        // objective, less the trust-region penalty (which is not part of the merit).
        let step_sq: f64 = delta[..self.n_core].iter().map(|d| d * d).sum();
        let dq = self.qp.as_ref().expect("built").objective(delta);
        let model =
            self.cost(&x.z, &x.nodes, &x.bnd) / self.spec.cost_scale + dq - w.trust * step_sq;
        let virtual_control: f64 = (0..2 * self.n_vc)
            .map(|r| z_new[self.n_core + r].abs())
            .sum();
        let point = self.evaluate(problem, z_new, w);
        let predicted = x.merit - model;
        self.notify(ScpEvent::Trial {
            iteration: it,
            merit: x.merit,
            model,
            trial_merit: point.merit,
            qp_objective: dq,
            trust_term: w.trust * step_sq,
        });
        let ratio = if predicted > 0.0 {
            (x.merit - point.merit) / predicted
        } else {
            f64::NAN
        };
        Trial {
            point,
            predicted,
            ratio,
            step: 0.0,
            virtual_control,
        }
    }

    /// Second-order correction against the Maratos effect: when the curvature of the
    /// constraints spoils the step, re-solve with the constraints shifted by their
    /// second-order residual at the trial point (same matrices, new b), and take the
    /// corrected point if its merit is lower.
    pub(super) fn correct<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        x: &Iterate<NX, NU>,
        sub: &Subproblem,
        trial: &mut Trial<NX, NU>,
        w: &Weights,
    ) -> Result<(), GpmError> {
        let spoiled = trial.predicted > 0.0
            && (trial.ratio.is_nan() || trial.ratio < self.settings.soc_ratio)
            && self.settings.second_order_correction;
        if spoiled {
            let t = &trial.point;
            let z_soc = self.second_order_correction(&x.z, &x.nodes, &sub.delta, &t.z, &t.nodes)?;
            if let Some(z_soc) = z_soc {
                let soc = self.evaluate(problem, z_soc, w);
                self.notify(ScpEvent::SecondOrderCorrection {
                    merit: soc.merit,
                    trial_merit: trial.point.merit,
                    defect: soc.defect,
                    trial_defect: trial.point.defect,
                });
                if soc.merit.is_finite() && soc.merit < trial.point.merit {
                    trial.point = soc;
                    trial.ratio = (x.merit - trial.point.merit) / trial.predicted;
                }
            }
        }
        Ok(())
    }

    /// The largest scaled step from `x` to `to` over the core variables.
    pub(super) fn step_length(&self, x: &Iterate<NX, NU>, to: &Iterate<NX, NU>) -> f64 {
        (0..self.n_core)
            .map(|i| (to.z[i] - x.z[i]).abs())
            .fold(0.0, f64::max)
    }

    /// Whether iteration `it` takes the trial step. The first step is always taken: it is
    /// the one that brings the guess onto the linear constraints (boundary conditions,
    /// segment end points), a move the trust region cannot shorten and the merit may well
    /// dislike.
    pub(super) fn judge(&self, it: usize, x: &Iterate<NX, NU>, trial: &Trial<NX, NU>) -> bool {
        let s = &self.settings;
        trial.point.merit.is_finite()
            && (it == 0
                || trial.ratio >= s.accept_ratio
                || trial.predicted <= s.negligible_prediction * (1.0 + x.merit.abs()))
    }

    /// The iteration's log entry.
    pub(super) fn log(
        &self,
        trial: &Trial<NX, NU>,
        sub: &Subproblem,
        w: &Weights,
        accepted: bool,
    ) -> IterationLog {
        let p = &trial.point;
        IterationLog {
            cost: self.cost(&p.z, &p.nodes, &p.bnd),
            max_defect: p.defect,
            max_path_violation: p.path_viol,
            step: trial.step,
            virtual_control: trial.virtual_control,
            qp_iterations: sub.iterations,
            qp_wall_s: sub.wall_s,
            trust_weight: w.trust,
            ratio: trial.ratio,
            predicted: trial.predicted,
            accepted,
        }
    }

    /// A rejected step: the trust region shrinks, and the solve ends when it has collapsed.
    pub(super) fn reject(&self, w: &mut Weights) -> Option<End> {
        w.trust *= self.settings.reject_factor;
        (w.trust > self.settings.max_trust_weight).then(|| {
            End::new(
                Status::NumericalFailure,
                "the trust region collapsed: no step improves the merit".into(),
            )
        })
    }

    /// After an accepted step to `x`: the subproblem's multipliers kept (for the exact
    /// Hessian), the row penalties moved to them, the trust region resized by the step's
    /// `ratio`.
    pub(super) fn adapt<P: OptimalControlProblem<NX, NU>>(
        &mut self,
        problem: &P,
        x: &mut Iterate<NX, NU>,
        w: &mut Weights,
        ratio: f64,
    ) {
        let s = self.settings;
        if s.exact_hessian {
            let y = self.qp.as_ref().expect("built by update_qp").z().to_vec();
            if self.observer.is_some() {
                let y = &y[..self.n_vc];
                let max_abs = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                let sum_abs: f64 = y.iter().map(|v| v.abs()).sum();
                self.notify(ScpEvent::Duals { max_abs, sum_abs });
            }
            w.duals = Some(y);
        }
        // Exact-penalty weights per row: above each multiplier, so the merit still has its
        // minimum at the solution, but no larger, so that second-order defects of rows that
        // hardly matter do not throttle every step.
        if let Some(y) = &w.duals {
            let (up, down) = (s.penalty_multiplier_factor, s.penalty_decrease_limit);
            for r in 0..self.n_vc {
                let target = (up * y[r].abs()).max(down * w.row_penalty[r]);
                w.row_penalty[r] = target.clamp(w.floor, w.cap);
            }
            self.rescore(problem, x, w);
        }
        if ratio > s.expand_ratio {
            w.trust = (w.trust * s.expand_factor).max(s.min_trust_weight);
        } else if ratio < s.shrink_ratio {
            w.trust *= s.shrink_factor;
        }
    }

    /// The stopping rules after an accepted step to `x` (`trial` measured it): converged
    /// (feasible and the watched merit flat over `stall_window` accepted iterations, or
    /// stationary), stalled (infeasible and the merit flat over half of `stall_after`, once
    /// the penalty escalations are spent, each of which restarts the record) or infeasible
    /// (stationary without feasibility). None: go on.
    pub(super) fn terminate<P: OptimalControlProblem<NX, NU>>(
        &self,
        problem: &P,
        x: &mut Iterate<NX, NU>,
        w: &mut Weights,
        run: &mut Progress,
        trial: &Trial<NX, NU>,
    ) -> Option<End> {
        let s = &self.settings;
        let feasible = x.defect <= s.defect_tolerance && x.path_viol <= s.path_tolerance;
        let watched = if s.regularization_residuals {
            self.primary_cost(&x.z, &x.nodes, &x.bnd) / self.spec.cost_scale
                + self.recovery_penalty(problem, &x.nodes)
        } else {
            x.merit
        };
        run.watched.push(watched);
        run.merits.push(x.merit);
        let n_acc = run.watched.len();
        let flat = n_acc > s.stall_window && {
            let before = run.watched[n_acc - 1 - s.stall_window];
            let norm = |j: f64| (2.0 * j.max(0.0)).sqrt();
            (before - watched).abs() <= s.cost_tolerance * (1.0 + watched.abs())
                || (s.residual_tolerance > 0.0
                    && (norm(before) - norm(watched)).abs() <= s.residual_tolerance)
        };
        if feasible && flat {
            return Some(End::new(Status::Converged, String::new()));
        }
        // Not converging: infeasible, and the merit (all of it: the penalties measure the
        // infeasibility) flat over the last half of `stall_after` accepted iterations.
        let n_m = run.merits.len();
        let span = s.stall_after.div_ceil(2);
        if !feasible
            && s.stall_after > 0
            && n_m >= s.stall_after
            && run.merits[n_m - 1 - span] - x.merit <= s.stall_improvement * (1.0 + x.merit.abs())
        {
            if w.escalations < s.penalty_escalations {
                w.escalations += 1;
                let f = s.penalty_escalation_factor;
                w.floor *= f;
                w.cap *= f;
                for p in &mut w.row_penalty {
                    *p = (*p * f).clamp(w.floor, w.cap);
                }
                self.rescore(problem, x, w);
                run.merits.clear();
                run.watched.clear();
                return None;
            }
            return Some(End::new(
                Status::Stalled,
                format!(
                    "merit flat over {span} accepted iterations with dynamics defect \
                     {:.3e} and path violation {:.3e}",
                    x.defect, x.path_viol
                ),
            ));
        }
        // A small step or a vanishing predicted reduction means stationarity only while the
        // trust region is not what holds the step back.
        let loose = w.trust <= s.loose_trust_factor * s.trust_weight;
        let still = loose
            && (trial.step <= s.step_tolerance
                || trial.predicted <= s.stationary_prediction * (1.0 + x.merit.abs()));
        if !still {
            return None;
        }
        Some(if feasible {
            End::new(Status::Converged, String::new())
        } else {
            End::new(
                Status::Infeasible,
                format!(
                    "iterates stopped moving with dynamics defect {:.3e} and path violation \
                     {:.3e}",
                    x.defect, x.path_viol
                ),
            )
        })
    }
}

//! Posing and solving an online replan from the flight's state (J_GPM2 to the target, from the
//! navigation estimate and measured attitude, with the estimated factors, seeded by the
//! active reference), and recording what became of it.

use super::config::{EnergyReserve, FlightConfig, ReplanFallback, ReplanSettings};
use super::outcome::{ReplanPath, ReplanRecord, ReplanStatus};
use super::replan_policy::Pending;
use crate::dynamics::idx;
use crate::trajectory::Solution;
use crate::trajectory::Status;
use crate::trajectory::gpm::GpmError;
use crate::trajectory::planner::PlannerSettings;
use crate::trajectory::reentry::{ReentryCost, TerminalConditions};
use crate::trajectory::replan::{ReplanGuess, ReplanProblem, Replanned};
use crate::vehicle::{CoeffFactors, Vehicle};
use std::time::Instant;

/// Samples of the active reference that seed a replan: the guess is interpolated linearly
/// onto at most ~100 collocation points, so 120 samples (15 s apart on a 1800 s remainder)
/// lose nothing.
const GUESS_SAMPLES: usize = 120;

/// What the flight asks of a replan beside its state: the switch time, s, and whether the
/// energy reserve is already released.
pub(super) struct Asked {
    pub(super) switch_s: f64,
    pub(super) reserve_released: bool,
}

/// Replan at `t` from `x0` with the factors `eta`, for a switch at `when.switch_s`, along the
/// `active` reference; the record is pushed to `records`, the solved reference returned to
/// wait for its switch (None: skipped, not converged or failed).
pub(super) fn replan(
    cfg: &FlightConfig,
    t: f64,
    x0: &[f64; 12],
    eta: &CoeffFactors,
    active: &Solution<12, 3>,
    when: Asked,
    records: &mut Vec<ReplanRecord>,
) -> Option<Pending> {
    let Asked {
        switch_s,
        reserve_released,
    } = when;
    let rs = &cfg.replan;
    let p = &rs.planner;
    // The replan starts at `t` in every case (its record, its wall time from `t`); with
    // `plan_from_switch` the problem starts at the switch, from the predicted state.
    let (t_plan, x_plan) = if rs.plan_from_switch && switch_s > t {
        let (now, then) = (active.state_at(t), active.state_at(switch_s));
        (
            switch_s,
            std::array::from_fn(|i| x0[i] + (then[i] - now[i])),
        )
    } else {
        (t, *x0)
    };
    let mut planning = cfg.vehicle;
    let m = rs.limit_margin_deg;
    planning.limits.alpha_min_deg += m;
    planning.limits.alpha_max_deg -= m;
    planning.limits.bank_max_deg -= m;
    let reserve = rs
        .energy_reserve
        .filter(|r| !reserve_released && x_plan[idx::V] >= r.release_below_mps);
    let mut problem = ReplanProblem {
        vehicle: planning,
        eta: *eta,
        t0_s: t_plan,
        x0: x_plan,
        cost: target_cost(rs),
        terminal: aimed_terminal(rs, reserve.as_ref()),
        // A late replan has less than the planner's minimum final time left.
        final_time_s: [
            t_plan + p.final_time_min_s.min(0.5 * (active.tf_s - t_plan)),
            t_plan + p.final_time_max_s,
        ],
        guess: ReplanGuess::from_reference(active, t_plan, GUESS_SAMPLES),
    };
    let mut rec = ReplanRecord {
        start_s: t,
        wall_s: 0.0,
        iterations: 0,
        // Until the solve says otherwise: a record is only pushed once it has.
        status: ReplanStatus::Error,
        accepted: false,
        switch_s: f64::NAN,
        delay_s: f64::NAN,
        planned_miss_m: f64::NAN,
        final_time_s: f64::NAN,
        recovery: None,
        flown_excess_pct: f64::NAN,
        problem: None,
        path: ReplanPath::Kept,
        note: String::new(),
    };
    let out = if let Some(outside) = problem.outside_domain() {
        rec.status = ReplanStatus::Skipped;
        rec.path = ReplanPath::Skipped;
        rec.note = outside.to_string();
        None
    } else {
        let start = Instant::now();
        let result = solve_or_fall_back(&mut problem, p, rs, reserve.is_some(), &mut rec);
        let wall_s = start.elapsed().as_secs_f64();
        rec.wall_s = wall_s;
        match result {
            Ok((solved, drop_m)) => {
                record_solved(&mut rec, cfg, solved, drop_m).map(|reference| Pending {
                    reference,
                    eta: *eta,
                    available_s: t + rec.iterations as f64 * rs.iteration_s,
                    switch_s,
                    record: records.len(),
                })
            }
            Err(e) => {
                rec.status = ReplanStatus::Error;
                rec.note = e.to_string();
                None
            }
        }
    };
    if cfg.record_replan_problems {
        rec.problem = Some(Box::new(problem));
    }
    records.push(rec);
    out
}

/// What a solved replan writes to its record; its reference when it is to be flown: converged
/// to the target, or the fallback's plan aimed `drop_m` below a target out of reach (the
/// record keeps the target solve's `stalled`, the path says `fallback`).
fn record_solved(
    rec: &mut ReplanRecord,
    cfg: &FlightConfig,
    solved: Replanned,
    drop_m: Option<f64>,
) -> Option<Solution<12, 3>> {
    let Replanned { plan, recovery } = solved;
    rec.iterations += plan.iterations();
    rec.final_time_s = plan.reference.tf_s;
    rec.planned_miss_m = target_miss_m(&cfg.vehicle, &plan.reference.final_state(), &cfg.replan);
    rec.recovery = Some(recovery);
    if let Some(drop_m) = drop_m {
        rec.status = ReplanStatus::Stalled;
        let sep = if rec.note.is_empty() { "" } else { "; " };
        rec.note = format!(
            "{}{sep}target out of reach (stalled): flying the nearest reachable plan, aimed \
             {drop_m:.0} m below it",
            rec.note
        );
        rec.accepted = true;
        rec.path = ReplanPath::Fallback;
        return Some(plan.reference);
    }
    rec.status = plan.reference.status.into();
    if plan.reference.status != Status::Converged {
        rec.note = plan.reference.message.clone();
        return None;
    }
    rec.accepted = true;
    rec.path = ReplanPath::Switched;
    Some(plan.reference)
}

/// Solve `problem` (spending a stalled reserve), and when its target is out of reach (the
/// solve stalled) fall back to the nearest reachable aim, if the settings have a fallback:
/// the plan to fly and the drop of its aim, m (None: aimed at the target itself).
fn solve_or_fall_back(
    problem: &mut ReplanProblem,
    p: &PlannerSettings,
    rs: &ReplanSettings,
    with_reserve: bool,
    rec: &mut ReplanRecord,
) -> Result<(Replanned, Option<f64>), GpmError> {
    let solved = solve_spending_reserve(problem, p, rs, with_reserve, rec)?;
    match rs.fallback {
        Some(f) if solved.plan.reference.status == Status::Stalled => {
            fall_back(problem, p, &f, solved, rec)
        }
        _ => Ok((solved, None)),
    }
}

/// The fallback of a replan that stalled (`stalled`): the same problem aimed `first_drop_m`
/// below the target's altitude, then twice as far, up to `max_drop_m`; the first aim that
/// converges and its drop, m, or the stalled solve when none does. Each aim has the planner's
/// own wall-time budget; the ladder is bounded by its length (four aims for 1–8 km), and an
/// aim out of reach costs a 3-DOF stage only (the 12-state stage is not run after a stalled
/// 3-DOF one). A budget shared with the whole replan was measured and not kept: the 12-state
/// stall before the ladder spends most of it, and the campaign lost 35 flights instead of 26
/// (docs/simulation.md, session 12).
fn fall_back(
    problem: &ReplanProblem,
    p: &PlannerSettings,
    f: &ReplanFallback,
    stalled: Replanned,
    rec: &mut ReplanRecord,
) -> Result<(Replanned, Option<f64>), GpmError> {
    let ReentryCost::TargetMiss { altitude_m, .. } = problem.cost else {
        return Ok((stalled, None));
    };
    let mut aimed = problem.clone();
    let mut drop_m = f.first_drop_m;
    while drop_m <= f.max_drop_m {
        if let ReentryCost::TargetMiss {
            altitude_m: ref mut a,
            ..
        } = aimed.cost
        {
            *a = altitude_m - drop_m;
        }
        let solved = aimed.solve(p)?;
        if solved.plan.reference.status == Status::Converged {
            rec.iterations += stalled.plan.iterations();
            return Ok((solved, Some(drop_m)));
        }
        rec.iterations += solved.plan.iterations();
        drop_m *= 2.0;
    }
    Ok((stalled, None))
}

/// The replan's terminal conditions: the settings' own, the terminal speed raised by the
/// energy reserve while it is carried.
fn aimed_terminal(rs: &ReplanSettings, reserve: Option<&EnergyReserve>) -> TerminalConditions {
    let mut terminal = rs.terminal;
    if let Some(r) = reserve {
        terminal.speed_mps += r.speed_mps;
    }
    terminal
}

/// Solve `problem`; when it carries the reserve (`with_reserve`) and stalls, the target is out
/// of reach with it, and the problem is solved again at the settings' own terminal conditions
/// (the reserve is there to be spent), which the record's note says.
fn solve_spending_reserve(
    problem: &mut ReplanProblem,
    p: &PlannerSettings,
    rs: &ReplanSettings,
    with_reserve: bool,
    rec: &mut ReplanRecord,
) -> Result<Replanned, GpmError> {
    let result = problem.solve(p);
    let stalled = matches!(&result, Ok(r) if r.plan.reference.status == Status::Stalled);
    if !(with_reserve && stalled) {
        return result;
    }
    if let Ok(first) = &result {
        rec.iterations += first.plan.iterations();
    }
    problem.terminal = rs.terminal;
    rec.note = "reserve released: the target was out of reach with it".into();
    problem.solve(p)
}

/// Distance from `x` to the replan target, m (altitude difference and great-circle distance at
/// the target's radius, combined).
pub(super) fn target_miss_m(v: &Vehicle, x: &[f64; 12], rs: &ReplanSettings) -> f64 {
    target_cost(rs).target_miss_m(v, x)
}

/// J_GPM2 to the replan target.
fn target_cost(rs: &crate::simulation::config::ReplanSettings) -> ReentryCost {
    ReentryCost::TargetMiss {
        altitude_m: rs.target.altitude_m,
        longitude_deg: rs.target.longitude_deg,
        latitude_deg: rs.target.latitude_deg,
    }
}

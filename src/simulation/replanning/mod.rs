//! Posing and solving an online replan from the flight's state (J_GPM2 to the target, from the
//! navigation estimate and measured attitude, with the estimated factors, seeded by the
//! active reference), and recording what became of it.

pub mod policy;

use super::config::{EnergyReserve, FlightConfig, ReplanFallback, ReplanSettings};
use super::outcome::{ReplanPath, ReplanRecord, ReplanStatus};
use crate::dynamics::idx;
use crate::trajectory::Solution;
use crate::trajectory::Status;
use crate::trajectory::glide::{ReentryCost, TerminalConditions};
use crate::trajectory::gpm::GpmError;
use crate::trajectory::planner::{PlannerSettings, Stages};
use crate::trajectory::replan::{ReplanGuess, ReplanProblem, Replanned};
use crate::vehicle::{CoeffFactors, Vehicle};
use policy::{Pending, remaining_flow};
use std::time::Instant;

/// Samples of the active reference that seed a replan: the guess is interpolated linearly
/// onto at most ~100 collocation points, so 120 samples (15 s apart on a 1800 s remainder)
/// lose nothing.
const GUESS_SAMPLES: usize = 120;

/// What the flight asks of a replan beside its state: the switch time, s, whether the
/// energy reserve is already released, and how far below the target the active reference
/// aims (0, or the drop of the fallback the flight flies), m.
pub(super) struct Asked {
    pub(super) switch_s: f64,
    pub(super) reserve_released: bool,
    pub(super) active_drop_m: f64,
}

/// Replan at `t` from `x0` with the estimated factors `eta` (covariance `eta_cov`; cautious,
/// [`cautious_factors`], while an energy reserve with a caution is carried), for a switch at `when.switch_s`, along the
/// `active` reference; the record is pushed to `records`, the solved reference returned to
/// wait for its switch (None: skipped, not converged or failed).
#[allow(clippy::too_many_arguments)]
pub(super) fn replan(
    cfg: &FlightConfig,
    t: f64,
    x0: &[f64; 12],
    eta: &CoeffFactors,
    eta_cov: &[[f64; 6]; 6],
    active: &Solution<12, 3>,
    when: Asked,
    records: &mut Vec<ReplanRecord>,
) -> Option<Pending> {
    let Asked {
        switch_s,
        reserve_released,
        active_drop_m,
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
    let planning = planning_vehicle(&cfg.vehicle, rs.limit_margin_deg);
    let reserve = rs
        .energy_reserve
        .filter(|r| !reserve_released && x_plan[idx::V] >= r.release_below_mps);
    // A flight flying a fallback has found its target out of reach: a later replan aims where
    // the fallback goes (and falls back further from there), instead of stalling on the
    // target again, which every later replan did in session 18's 1000-run campaign on the
    // horizon-sized mesh (82 of its 118 stalls). Not while the energy reserve is carried:
    // the low-speed terms that set the remaining range are not yet seen, and a fallback
    // found then is provisional (run 292 fell back 4 km at 890 s and reached a 1 km aim at
    // 1066 s).
    let aim_drop_m = if reserve.is_some() || !active_drop_m.is_finite() {
        0.0
    } else {
        active_drop_m
    };
    let mut problem = ReplanProblem {
        vehicle: planning,
        eta: planned_factors(&cfg.vehicle, reserve.as_ref(), active, t_plan, eta, eta_cov),
        t0_s: t_plan,
        x0: x_plan,
        cost: target_cost(rs, aim_drop_m),
        terminal: aimed_terminal(rs, reserve.as_ref()),
        // A late replan has less than the planner's minimum final time left.
        final_time_s: [
            t_plan + p.final_time_min_s.min(0.5 * (active.tf_s - t_plan)),
            t_plan + p.final_time_max_s,
        ],
        guess: ReplanGuess::from_reference(active, t_plan, GUESS_SAMPLES),
    };
    let mut rec = ReplanRecord::asked(t);
    let out = if let Some(why) = not_plannable(&problem, p, rs.max_start_excess_pct) {
        rec.status = ReplanStatus::Skipped;
        rec.path = ReplanPath::Skipped;
        rec.note = why;
        None
    } else {
        let start = Instant::now();
        let with_reserve = reserve.map(|_| eta);
        let result = solve_or_fall_back(&mut problem, p, rs, with_reserve, aim_drop_m, &mut rec);
        let wall_s = start.elapsed().as_secs_f64();
        rec.wall_s = wall_s;
        match result {
            Ok((solved, fell_back)) => record_solved(&mut rec, cfg, solved, aim_drop_m, fell_back)
                .map(|reference| Pending {
                    reference,
                    eta: problem.eta,
                    available_s: t + rec.iterations as f64 * rs.iteration_s,
                    switch_s,
                    record: records.len(),
                }),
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

/// Why `problem` is not planned from, if it is not: a start outside the planner's state
/// bounds (infeasible by construction), or further beyond a path limit than
/// `max_start_excess_pct` of it (the planning limit, with the margins of `p`).
fn not_plannable(
    problem: &ReplanProblem,
    p: &PlannerSettings,
    max_start_excess_pct: f64,
) -> Option<String> {
    if let Some(outside) = problem.outside_domain() {
        return Some(outside.to_string());
    }
    let excess_pct = 100.0 * problem.path_excess(p, &problem.x0, problem.t0_s);
    (excess_pct > max_start_excess_pct).then(|| {
        format!(
            "the start is {excess_pct:.0} % over a path limit, beyond the {max_start_excess_pct} % \
             a replan may start from: the vehicle has left its corridor"
        )
    })
}

/// The vehicle the replan plans for: `v` with its α and σ limits tightened by `margin_deg`
/// (they bind at the collocation points only).
fn planning_vehicle(v: &Vehicle, margin_deg: f64) -> Vehicle {
    let mut planning = *v;
    planning.limits.alpha_min_deg += margin_deg;
    planning.limits.alpha_max_deg -= margin_deg;
    planning.limits.bank_max_deg -= margin_deg;
    planning
}

/// The factors a replan plans with: the estimates `eta`, made cautious ([`cautious_factors`])
/// while a `reserve` with a caution is carried.
fn planned_factors(
    v: &Vehicle,
    reserve: Option<&EnergyReserve>,
    active: &Solution<12, 3>,
    t_plan: f64,
    eta: &CoeffFactors,
    eta_cov: &[[f64; 6]; 6],
) -> CoeffFactors {
    match reserve {
        Some(r) if r.caution_sigma > 0.0 => cautious_factors(
            v,
            &remaining_flow(active, t_plan),
            eta,
            eta_cov,
            r.caution_sigma,
        ),
        _ => *eta,
    }
}

/// What a solved replan writes to its record; its reference when it is to be flown: converged
/// to its aim (the target, or `aim_drop_m` below it where the flight's fallback goes), or the
/// fallback's plan aimed `fell_back` m below a target out of reach (the record keeps the
/// target solve's `stalled`, the path says `fallback`).
fn record_solved(
    rec: &mut ReplanRecord,
    cfg: &FlightConfig,
    solved: Replanned,
    aim_drop_m: f64,
    fell_back: Option<f64>,
) -> Option<Solution<12, 3>> {
    let Replanned { plan, recovery } = solved;
    rec.iterations += plan.iterations();
    rec.final_time_s = plan.reference.tf_s;
    rec.planned_miss_m = target_miss_m(&cfg.vehicle, &plan.reference.final_state(), &cfg.replan);
    rec.recovery = Some(recovery);
    let sep = if rec.note.is_empty() { "" } else { "; " };
    if let Some(drop_m) = fell_back {
        rec.status = ReplanStatus::Stalled;
        rec.note = format!(
            "{}{sep}target out of reach (stalled): flying the nearest reachable plan, aimed \
             {drop_m:.0} m below it",
            rec.note
        );
        rec.accepted = true;
        rec.aim_drop_m = drop_m;
        rec.path = ReplanPath::Fallback;
        return Some(plan.reference);
    }
    rec.status = plan.reference.status.into();
    if plan.reference.status != Status::Converged {
        rec.note = plan.reference.message.clone();
        return None;
    }
    rec.accepted = true;
    rec.aim_drop_m = aim_drop_m;
    if aim_drop_m > 0.0 {
        rec.note = format!(
            "{}{sep}aimed {aim_drop_m:.0} m below the target, where the flight's fallback goes",
            rec.note
        );
        rec.path = ReplanPath::Fallback;
    } else {
        rec.path = ReplanPath::Switched;
    }
    Some(plan.reference)
}

/// Solve `problem` (spending a stalled reserve), and when its aim is out of reach (the solve
/// stalled) fall back to the nearest reachable aim below it, if the settings have a fallback:
/// the plan to fly and the drop of the aim it fell back to, m (None: the problem's own aim,
/// `aim_drop_m` below the target).
fn solve_or_fall_back(
    problem: &mut ReplanProblem,
    p: &PlannerSettings,
    rs: &ReplanSettings,
    with_reserve: Option<&CoeffFactors>,
    aim_drop_m: f64,
    rec: &mut ReplanRecord,
) -> Result<(Replanned, Option<f64>), GpmError> {
    let solved = solve_spending_reserve(problem, p, rs, with_reserve, rec)?;
    match rs.fallback {
        Some(f) if solved.plan.reference.status == Status::Stalled => {
            fall_back(problem, p, rs, &f, solved, aim_drop_m, rec)
        }
        _ => Ok((solved, None)),
    }
}

/// The fallback of a replan that stalled (`stalled`): the same problem aimed `first_drop_m`
/// below the target's altitude (twice the drop of the aim it stalled at, `aim_drop_m`, when
/// that was a fallback's), then twice as far, up to `max_drop_m`; the first aim that
/// converges and its drop, m, or the stalled solve when none does. Each aim has the planner's
/// own wall-time budget; the ladder is bounded by its length (four aims for 1–8 km), and an
/// aim out of reach costs a 3-DOF stage only (the 12-state stage is not run after a stalled
/// 3-DOF one). A budget shared with the whole replan was measured and not kept: the 12-state
/// stall before the ladder spends most of it, and the campaign lost 35 flights instead of 26
/// (docs/simulation.md, session 12). The ladder stops when the replan's own budget
/// (`rs.max_iterations`) is spent.
fn fall_back(
    problem: &ReplanProblem,
    p: &PlannerSettings,
    rs: &ReplanSettings,
    f: &ReplanFallback,
    stalled: Replanned,
    aim_drop_m: f64,
    rec: &mut ReplanRecord,
) -> Result<(Replanned, Option<f64>), GpmError> {
    let ReentryCost::TargetMiss { altitude_m, .. } = problem.cost else {
        return Ok((stalled, None));
    };
    let target_altitude_m = altitude_m + aim_drop_m;
    let mut aimed = problem.clone();
    let mut drop_m = if aim_drop_m > 0.0 {
        2.0 * aim_drop_m
    } else {
        f.first_drop_m
    };
    while drop_m <= f.max_drop_m {
        if let ReentryCost::TargetMiss {
            altitude_m: ref mut a,
            ..
        } = aimed.cost
        {
            *a = target_altitude_m - drop_m;
        }
        let Some(budgeted) = with_budget(p, rs, rec.iterations + stalled.plan.iterations()) else {
            break;
        };
        let solved = aimed.solve(&budgeted)?;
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

/// Solve `problem`; when it carries the reserve (`with_reserve`: the estimated factors, which
/// a cautious reserve moved) and stalls, the target is out of reach with it, and the problem
/// is solved again at the settings' own terminal conditions with the estimates themselves
/// (the reserve is there to be spent), which the record's note says.
fn solve_spending_reserve(
    problem: &mut ReplanProblem,
    p: &PlannerSettings,
    rs: &ReplanSettings,
    with_reserve: Option<&CoeffFactors>,
    rec: &mut ReplanRecord,
) -> Result<Replanned, GpmError> {
    let first = solve_reseeding_a_stall(problem, p, rs, rec)?;
    let stalled = first.plan.reference.status == Status::Stalled;
    let Some(estimates) = with_reserve.filter(|_| stalled) else {
        return Ok(first);
    };
    let Some(again) = again_through_both_stages(p, rs, &first, rec) else {
        return Ok(first);
    };
    problem.terminal = rs.terminal;
    problem.eta = *estimates;
    rec.note = "reserve released: the target was out of reach with it".into();
    problem.solve(&again)
}

/// Solve `problem`; when its seed reached the target (a previous replan's reference: the
/// 12-state stage alone, [`Stages::TwelveStateOnly`]) and that stalls, or stops at a
/// `reseed_max_iterations` below the stage's own limit, solve it again through both stages,
/// the first solve's iterations charged to `rec`. Measured on 12 stalled event
/// replans of lost or short flights (docs/trajectory.md, session 14): the 3-DOF stage shows
/// a target out of reach in 0.25–0.5 s where the 12-state stage from the old seed took
/// 3.5–5.5 s to stall, and it finds the plan of one of them (run 523 at 1310 s, 1.2 m) that
/// the old seed's neighbourhood did not.
fn solve_reseeding_a_stall(
    problem: &ReplanProblem,
    p: &PlannerSettings,
    rs: &ReplanSettings,
    rec: &mut ReplanRecord,
) -> Result<Replanned, GpmError> {
    let first = problem.solve(&PlannerSettings {
        iteration_budget: rs.max_iterations,
        ..*p
    })?;
    let capped = p.reseed_max_iterations < p.max_iterations;
    let unfinished = match first.plan.reference.status {
        Status::Stalled => true,
        Status::IterationLimit => capped,
        _ => false,
    };
    if !unfinished || problem.stages(p) != Stages::TwelveStateOnly {
        return Ok(first);
    }
    let Some(again) = again_through_both_stages(p, rs, &first, rec) else {
        return Ok(first);
    };
    problem.solve(&again)
}

/// The settings of a solve again through both stages after `first`, whose iterations are then
/// charged to `rec`; None (nothing charged) when the replan's budget is spent.
fn again_through_both_stages(
    p: &PlannerSettings,
    rs: &ReplanSettings,
    first: &Replanned,
    rec: &mut ReplanRecord,
) -> Option<PlannerSettings> {
    let again = with_budget(
        &both_stages(p),
        rs,
        rec.iterations + first.plan.iterations(),
    )?;
    rec.iterations += first.plan.iterations();
    Some(again)
}

/// `p` for the next solve of a replan that has spent `spent` SCP iterations, with what is
/// left of the replan's budget (`rs.max_iterations`) as the plan's; None when nothing is.
fn with_budget(p: &PlannerSettings, rs: &ReplanSettings, spent: usize) -> Option<PlannerSettings> {
    match rs.max_iterations {
        None => Some(*p),
        Some(max) => (spent < max).then(|| PlannerSettings {
            iteration_budget: Some(max - spent),
            ..*p
        }),
    }
}

/// `p` with both stages for every problem (no reseeding from a seed that reaches the target).
fn both_stages(p: &PlannerSettings) -> PlannerSettings {
    PlannerSettings {
        reseed_miss_m: 0.0,
        ..*p
    }
}

/// The factors a cautious replan plans with (eq. 12's η): the estimates `eta` moved by `k`
/// standard deviations of the mean lift-to-drag ratio over the flow conditions `flow` ((α, V),
/// rad and m/s: the rest of the flight), in the direction the filter's factor covariance `cov`
/// allows most, δη = −k·P·g / √(gᵀ·P·g), with g the gradient of that mean ratio: the point of
/// the k-σ ellipsoid where the ratio is lowest. A direction the filter has seen has little
/// variance and hardly moves; the low-speed terms it has not seen move by up to k of their σ.
/// Each factor stays at least `MIN_FACTOR`.
pub(super) fn cautious_factors(
    v: &Vehicle,
    flow: &[(f64, f64)],
    eta: &CoeffFactors,
    cov: &[[f64; 6]; 6],
    k: f64,
) -> CoeffFactors {
    const MIN_FACTOR: f64 = 0.05;
    if k <= 0.0 || flow.is_empty() {
        return *eta;
    }
    let g = mean_lift_to_drag_gradient(v, flow, eta);
    let pg: [f64; 6] = std::array::from_fn(|i| (0..6).map(|j| cov[i][j] * g[j]).sum());
    let var: f64 = (0..6).map(|i| g[i] * pg[i]).sum();
    if !(var > 0.0 && var.is_finite()) {
        return *eta;
    }
    let e = eta.to_array();
    let scale = k / var.sqrt();
    CoeffFactors::from_array(std::array::from_fn(|i| {
        (e[i] - scale * pg[i]).max(MIN_FACTOR)
    }))
}

/// Gradient with respect to the factors (in [`CoeffFactors::to_array`]'s order) of the mean
/// L/D = C_L/C_D over `flow` at `eta`. C_L and C_D are linear in the factors (eq. 12), so each
/// factor's term is the coefficient with that factor alone at 1.
fn mean_lift_to_drag_gradient(v: &Vehicle, flow: &[(f64, f64)], eta: &CoeffFactors) -> [f64; 6] {
    let unit = |i: usize| CoeffFactors::from_array(std::array::from_fn(|j| f64::from(i == j)));
    let mut g = [0.0; 6];
    for &(alpha, speed) in flow {
        let (cl, cd) = (v.aero.cl(alpha, speed, eta), v.aero.cd(alpha, speed, eta));
        for (i, gi) in g.iter_mut().enumerate() {
            let u = unit(i);
            let (dcl, dcd) = (v.aero.cl(alpha, speed, &u), v.aero.cd(alpha, speed, &u));
            *gi += (dcl * cd - cl * dcd) / (cd * cd);
        }
    }
    g.map(|gi| gi / flow.len() as f64)
}

/// Distance from `x` to the replan target, m (altitude difference and great-circle distance at
/// the target's radius, combined).
pub(super) fn target_miss_m(v: &Vehicle, x: &[f64; 12], rs: &ReplanSettings) -> f64 {
    target_cost(rs, 0.0).target_miss_m(v, x)
}

/// J_GPM2 to the replan target.
/// The replan's cost: the miss of the target, aimed `aim_drop_m` below its altitude.
fn target_cost(rs: &crate::simulation::config::ReplanSettings, aim_drop_m: f64) -> ReentryCost {
    ReentryCost::TargetMiss {
        altitude_m: rs.target.altitude_m - aim_drop_m,
        longitude_deg: rs.target.longitude_deg,
        latitude_deg: rs.target.latitude_deg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mean L/D over `flow` at `eta`.
    fn mean_ld(v: &Vehicle, flow: &[(f64, f64)], eta: &CoeffFactors) -> f64 {
        flow.iter()
            .map(|&(a, s)| v.aero.cl(a, s, eta) / v.aero.cd(a, s, eta))
            .sum::<f64>()
            / flow.len() as f64
    }

    /// A late glide: α 10°, 3000 down to 800 m/s.
    fn late_flow() -> Vec<(f64, f64)> {
        (0..=10)
            .map(|k| (10f64.to_radians(), 3000.0 - 220.0 * k as f64))
            .collect()
    }

    #[test]
    fn a_cautious_plan_lowers_the_mean_lift_to_drag_ratio_by_k_sigma() {
        let v = Vehicle::default();
        let flow = late_flow();
        let eta = CoeffFactors::NOMINAL;
        // The filter has seen the high-speed terms (σ 0.002) but not C_D2 and C_L2 (σ 0.3,
        // its prior); C_L0 and C_L1 correlated as a near-constant α makes them.
        let mut cov = [[0.0; 6]; 6];
        for (i, s) in [0.002, 0.002, 0.3, 0.002, 0.002, 0.3].iter().enumerate() {
            cov[i][i] = s * s;
        }
        cov[3][4] = 0.9 * 0.002 * 0.002;
        cov[4][3] = cov[3][4];
        // To first order the ratio falls by k·√(gᵀPg): at k = 0.05 the curvature of 1/C_D
        // is under 0.5 % of it (at 0.5 it is 4 %).
        let g = mean_lift_to_drag_gradient(&v, &flow, &eta);
        let sigma: f64 = (0..6)
            .map(|i| (0..6).map(|j| g[i] * cov[i][j] * g[j]).sum::<f64>())
            .sum::<f64>()
            .sqrt();
        let small = cautious_factors(&v, &flow, &eta, &cov, 0.05);
        let drop = mean_ld(&v, &flow, &eta) - mean_ld(&v, &flow, &small);
        assert!(
            (drop - 0.05 * sigma).abs() < 0.005 * 0.05 * sigma,
            "L/D fell by {drop:.5}, k·σ = {:.5}",
            0.05 * sigma
        );
        let k = 0.5;
        let moved = cautious_factors(&v, &flow, &eta, &cov, k);
        // Less lift and more drag at low speed, the seen terms hardly moved.
        let (m, e) = (moved.to_array(), eta.to_array());
        assert!(m[2] > e[2] + 0.05 && m[5] < e[5] - 0.05, "{m:?}");
        for i in [0, 1, 3, 4] {
            assert!((m[i] - e[i]).abs() < 0.01, "factor {i} moved to {}", m[i]);
        }
        // The gradient against central differences of the ratio itself.
        for i in 0..6 {
            let h = 1e-6;
            let (mut up, mut dn) = (e, e);
            up[i] += h;
            dn[i] -= h;
            let fd = (mean_ld(&v, &flow, &CoeffFactors::from_array(up))
                - mean_ld(&v, &flow, &CoeffFactors::from_array(dn)))
                / (2.0 * h);
            assert!(
                (fd - g[i]).abs() < 1e-6 * (1.0 + fd.abs()),
                "∂/∂η{i}: {fd} vs {}",
                g[i]
            );
        }
    }

    /// The first problem of the regression set, with the campaign's planning margins.
    /// The first problem of a captured set in tests/data.
    fn first_problem(file: &str) -> ReplanProblem {
        let path = format!("{}/tests/data/{file}", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).expect("a captured set");
        let line: serde_json::Value =
            serde_json::from_str(text.lines().next().expect("a line")).expect("JSON");
        serde_json::from_value(line["problem"].clone()).expect("a replan problem")
    }

    fn regression_problem() -> (ReplanProblem, PlannerSettings) {
        let problem = first_problem("replan_problems.jsonl");
        let p = PlannerSettings {
            heat_rate_margin: 0.12,
            dynamic_pressure_margin: 0.12,
            ..PlannerSettings::online()
        };
        (problem, p)
    }

    #[test]
    fn a_start_far_beyond_a_path_limit_is_not_planned_from() {
        let (mut problem, p) = regression_problem();
        // The excess the replan sees is eq. 5's against the planning limits.
        let planning = p.with_path_margins(&problem.vehicle);
        let eq5_pct = |x: &[f64; 12]| {
            planning
                .path_quantities(x[idx::R], x[idx::V], x[idx::ALPHA], &problem.eta)
                .excess_pct(&planning.limits)
                .into_iter()
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let at_start = 100.0 * problem.path_excess(&p, &problem.x0, problem.t0_s);
        assert!((at_start - eq5_pct(&problem.x0)).abs() < 1e-9, "{at_start}");
        // A first replan: 18 % over the planning limit, well inside what is planned from.
        assert!(at_start < 100.0, "{at_start} %");
        assert_eq!(not_plannable(&problem, &p, 100.0), None);
        // Lower the start (bisection on the radius) until it is 150 % over a limit.
        let (mut lo, mut hi) = (problem.x0[idx::R] - 30_000.0, problem.x0[idx::R]);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            let mut x = problem.x0;
            x[idx::R] = mid;
            if eq5_pct(&x) > 150.0 {
                lo = mid
            } else {
                hi = mid
            }
        }
        problem.x0[idx::R] = hi;
        let over = 100.0 * problem.path_excess(&p, &problem.x0, problem.t0_s);
        assert!((over - 150.0).abs() < 1e-6, "{over}");
        let why = not_plannable(&problem, &p, 100.0).expect("skipped");
        assert!(why.contains("150 % over a path limit"), "{why}");
        assert_eq!(not_plannable(&problem, &p, 150.5), None);
        assert_eq!(not_plannable(&problem, &p, f64::INFINITY), None);
    }

    /// A replan's budget (`[flight.replan] max_iterations`) bounds all its solves: a target
    /// out of reach (run 50 at 1170 s, 367 m short) stalls and falls back through its aims
    /// without one (more than 30 SCP iterations), and stops at 30 with one.
    #[test]
    fn a_replans_iteration_budget_bounds_its_fallback() {
        let problem = first_problem("stalled_replans.jsonl");
        let p = PlannerSettings {
            heat_rate_margin: 0.12,
            dynamic_pressure_margin: 0.12,
            qp_tolerance: 1e-4,
            virtual_control_cap: 1e4,
            miss_tolerance_m: 1.0,
            ..PlannerSettings::online()
        };
        let spent = |max_iterations: Option<usize>| {
            let rs = ReplanSettings {
                max_iterations,
                fallback: Some(ReplanFallback {
                    first_drop_m: 1000.0,
                    max_drop_m: 8000.0,
                }),
                ..ReplanSettings::default()
            };
            let mut rec = ReplanRecord::asked(problem.t0_s);
            let (solved, _) =
                solve_or_fall_back(&mut problem.clone(), &p, &rs, None, 0.0, &mut rec)
                    .expect("solves");
            rec.iterations + solved.plan.iterations()
        };
        let free = spent(None);
        assert!(free > 30, "{free} iterations without a budget");
        let bounded = spent(Some(30));
        assert!(bounded <= 30, "{bounded} iterations with a budget of 30");
        let rs = ReplanSettings {
            max_iterations: Some(30),
            ..ReplanSettings::default()
        };
        assert_eq!(with_budget(&p, &rs, 30), None);
        assert_eq!(
            with_budget(&p, &rs, 12).map(|b| b.iteration_budget),
            Some(Some(18))
        );
    }

    #[test]
    fn without_caution_or_variance_the_estimates_are_planned_with() {
        let v = Vehicle::default();
        let eta = CoeffFactors::from_array([1.1, 0.9, 1.05, 0.95, 1.02, 0.97]);
        let cov = [[0.0; 6]; 6];
        assert_eq!(cautious_factors(&v, &late_flow(), &eta, &cov, 1.0), eta);
        let mut some = cov;
        some[2][2] = 0.01;
        assert_eq!(cautious_factors(&v, &late_flow(), &eta, &some, 0.0), eta);
        assert_eq!(cautious_factors(&v, &[], &eta, &some, 1.0), eta);
    }
}

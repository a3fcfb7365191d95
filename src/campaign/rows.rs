//! The run table: one row per run, its columns in the order of `reentry_schema::run`
//! (docs/results.md), from the runs' inputs and outcomes.

use super::definition::Campaign;
use super::runner::RunRow;
use crate::results::Table;
use crate::simulation::FlightOutcome;
use reentry_schema::run as col;

/// The run table of `rows` (columns documented in docs/results.md): the run's identity and
/// inputs, its terminal errors, its path figures, its replans, its estimates.
pub fn rows_table(campaign: &Campaign, rows: &[RunRow]) -> Table {
    let mut t = Table::default();
    identity_columns(&mut t, campaign, rows);
    terminal_columns(&mut t, rows);
    path_columns(&mut t, campaign, rows);
    replan_columns(&mut t, rows);
    let f = |g: &dyn Fn(&FlightOutcome) -> f64| per_run(rows, g);
    t.f64(col::UKF_CL_ERROR_PCT_100S.name, f(&|o| o.cl_error_100s_pct));
    t.f64(col::UKF_CD_ERROR_PCT_100S.name, f(&|o| o.cd_error_100s_pct));
    t.f64(col::RUN_WALL_S.name, f(&|o| o.wall_s));
    t
}

/// Each run's value of `g`, NaN for a run without an outcome.
fn per_run(rows: &[RunRow], g: &dyn Fn(&FlightOutcome) -> f64) -> Vec<f64> {
    rows.iter()
        .map(|r| r.outcome.as_ref().map_or(f64::NAN, g))
        .collect()
}

/// The run's id, seed, status, success and reason, its dispersed quantities and whether it
/// had an actuator failure.
fn identity_columns(t: &mut Table, campaign: &Campaign, rows: &[RunRow]) {
    let quantities = campaign.quantities();
    t.u64(
        col::RUN_ID.name,
        rows.iter().map(|r| r.inputs.run_id).collect(),
    );
    t.u64(col::SEED.name, rows.iter().map(|r| r.inputs.seed).collect());
    t.str(
        col::STATUS.name,
        rows.iter().map(|r| r.status.as_str().to_string()).collect(),
    );
    t.bool(col::SUCCESS.name, rows.iter().map(|r| r.success).collect());
    t.opt_str(
        col::REASON.name,
        rows.iter().map(|r| r.reason.clone()).collect(),
    );
    for (i, q) in quantities.iter().enumerate() {
        t.f64(q, rows.iter().map(|r| r.inputs.values[i]).collect());
    }
    t.bool(
        col::FAILURE_APPLIED.name,
        rows.iter()
            .map(|r| r.inputs.flight.failure.is_some())
            .collect(),
    );
}

/// The terminal errors against the active reference's final point and the target miss.
fn terminal_columns(t: &mut Table, rows: &[RunRow]) {
    let f = |g: &dyn Fn(&FlightOutcome) -> f64| per_run(rows, g);
    t.f64(col::FINAL_TIME_S.name, f(&|o| o.end_time_s));
    t.f64(
        col::FINAL_ALTITUDE_ERROR_M.name,
        f(&|o| o.terminal.altitude_m),
    );
    t.f64(
        col::FINAL_POSITION_ERROR_M.name,
        f(&|o| o.terminal.position_m),
    );
    t.f64(col::FINAL_EAST_ERROR_M.name, f(&|o| o.terminal.east_m));
    t.f64(col::FINAL_NORTH_ERROR_M.name, f(&|o| o.terminal.north_m));
    t.f64(
        col::FINAL_SPEED_ERROR_MPS.name,
        f(&|o| o.terminal.speed_mps),
    );
    t.f64(
        col::FINAL_GAMMA_ERROR_DEG.name,
        f(&|o| o.terminal.flight_path_deg),
    );
    t.f64(
        col::FINAL_HEADING_ERROR_DEG.name,
        f(&|o| o.terminal.heading_deg),
    );
    t.f64(col::TARGET_MISS_M.name, f(&|o| o.target_miss_m));
}

/// The path figures: the maxima of eq. 5's quantities, the time over and the excess of each
/// limit, the guard's time, the flow-angle figures.
fn path_columns(t: &mut Table, campaign: &Campaign, rows: &[RunRow]) {
    let limits = campaign.vehicle.limits;
    let f = |g: &dyn Fn(&FlightOutcome) -> f64| per_run(rows, g);
    t.f64(
        col::MAX_HEAT_RATE_W_M2.name,
        f(&|o| o.path.heat_rate_max_w_m2),
    );
    t.f64(
        col::MAX_DYNAMIC_PRESSURE_PA.name,
        f(&|o| o.path.dynamic_pressure_max_pa),
    );
    t.f64(col::MAX_LOAD_FACTOR.name, f(&|o| o.path.load_factor_max));
    t.f64(
        col::HEAT_RATE_VIOLATION_S.name,
        f(&|o| o.path.heat_rate_over_s),
    );
    t.f64(
        col::DYNAMIC_PRESSURE_VIOLATION_S.name,
        f(&|o| o.path.dynamic_pressure_over_s),
    );
    t.f64(
        col::LOAD_FACTOR_VIOLATION_S.name,
        f(&|o| o.path.load_factor_over_s),
    );
    for (i, c) in [
        col::HEAT_RATE_EXCESS_PCT,
        col::DYNAMIC_PRESSURE_EXCESS_PCT,
        col::LOAD_FACTOR_EXCESS_PCT,
    ]
    .into_iter()
    .enumerate()
    {
        t.f64(c.name, f(&|o| o.path.excess_pct(&limits)[i]));
    }
    t.f64(col::PATH_GUARD_S.name, f(&|o| o.path_guard_s));
    t.f64(
        col::FLOW_ANGLE_VIOLATION_S.name,
        f(&|o| o.path.alpha_over_s + o.path.beta_over_s + o.path.bank_over_s),
    );
    t.f64(
        col::ALPHA_MIN_DEG.name,
        f(&|o| o.path.alpha_min_rad.to_degrees()),
    );
    t.f64(
        col::ALPHA_MAX_DEG.name,
        f(&|o| o.path.alpha_max_rad.to_degrees()),
    );
    t.f64(
        col::BANK_MAX_ABS_DEG.name,
        f(&|o| o.path.bank_max_abs_rad.to_degrees()),
    );
    t.f64(
        col::ATTITUDE_ERROR_STD_DEG.name,
        f(&|o| o.attitude_error_std_max_deg()),
    );
}

/// The replans: counts, wall times, iterations, each replan's status, path and wall time, and
/// the largest path excess a replan started from and planned.
fn replan_columns(t: &mut Table, rows: &[RunRow]) {
    let f = |g: &dyn Fn(&FlightOutcome) -> f64| per_run(rows, g);
    t.f64(col::REPLAN_COUNT.name, f(&|o| o.replans.len() as f64));
    t.f64(col::REPLAN_WALL_S.name, f(&|o| o.replan_wall_s()));
    t.f64(
        col::REPLAN_ITERATIONS.name,
        f(&|o| o.replans.iter().map(|r| r.iterations as f64).sum()),
    );
    // Per replan, in replan order; an empty list for a run without replans (or without an
    // outcome).
    let per_replan = |f: &dyn Fn(&crate::simulation::ReplanRecord) -> String| {
        rows.iter()
            .map(|r| {
                r.outcome
                    .as_ref()
                    .map_or_else(Vec::new, |o| o.replans.iter().map(f).collect())
            })
            .collect::<Vec<Vec<String>>>()
    };
    t.str_list(
        col::REPLAN_STATUS.name,
        per_replan(&|x| x.status.as_str().to_string()),
    );
    t.str_list(
        col::REPLAN_PATH.name,
        per_replan(&|x| x.path.as_str().to_string()),
    );
    t.f64_list(
        col::REPLAN_EACH_WALL_S.name,
        rows.iter()
            .map(|r| {
                r.outcome
                    .as_ref()
                    .map_or_else(Vec::new, |o| o.replans.iter().map(|x| x.wall_s).collect())
            })
            .collect(),
    );
    t.f64(
        col::REPLAN_MAX_WALL_S.name,
        f(&|o| o.replans.iter().map(|r| r.wall_s).fold(0.0, f64::max)),
    );
    t.f64(
        col::REPLAN_START_EXCESS_MAX_PCT.name,
        f(&|o| {
            o.replans
                .iter()
                .filter_map(|r| r.recovery.map(|x| 100.0 * x.start_excess))
                .fold(f64::NAN, f64::max)
        }),
    );
    t.f64(
        col::REPLAN_PLANNED_EXCESS_MAX_PCT.name,
        f(&|o| {
            o.replans
                .iter()
                .filter(|r| r.accepted)
                .filter_map(|r| r.recovery.map(|x| 100.0 * x.planned_max_excess))
                .fold(f64::NAN, f64::max)
        }),
    );
}

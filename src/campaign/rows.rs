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
    t.f64(
        col::CL_ERROR_SNAPSHOT_PCT.name,
        f(&|o| o.cl_error_snapshot_pct),
    );
    t.f64(
        col::CD_ERROR_SNAPSHOT_PCT.name,
        f(&|o| o.cd_error_snapshot_pct),
    );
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
    t.f64(col::FINAL_TIME_S.name, f(&|o| o.final_time_s));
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
        col::FINAL_FLIGHT_PATH_ERROR_DEG.name,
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
        f(&|o| o.path.max_heat_rate_w_m2),
    );
    t.f64(
        col::MAX_DYNAMIC_PRESSURE_PA.name,
        f(&|o| o.path.max_dynamic_pressure_pa),
    );
    t.f64(col::MAX_LOAD_FACTOR.name, f(&|o| o.path.max_load_factor));
    t.f64(
        col::HEAT_RATE_VIOLATION_S.name,
        f(&|o| o.path.heat_rate_violation_s),
    );
    t.f64(
        col::DYNAMIC_PRESSURE_VIOLATION_S.name,
        f(&|o| o.path.dynamic_pressure_violation_s),
    );
    t.f64(
        col::LOAD_FACTOR_VIOLATION_S.name,
        f(&|o| o.path.load_factor_violation_s),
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
        f(&|o| o.path.alpha_violation_s + o.path.beta_violation_s + o.path.bank_violation_s),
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

#[cfg(test)]
mod tests {
    use super::*;
    use reentry_schema::RunStatus;
    use reentry_schema::run::{HEAD, TAIL};

    /// Every column the run table is written with is a schema constant, in the schema's
    /// order: [`HEAD`], the campaign's dispersed quantities sorted by name, [`TAIL`]; a run
    /// without an outcome (an error) has the same columns as one with.
    #[test]
    fn the_run_table_has_the_schemas_columns_in_its_order() {
        let text = "name = \"c\"\nruns = 2\nseed = 3\n[dispersions]\n\
                    initial_speed_mps = { dist = \"normal\", mean = 0.0, sigma = 5.0 }\n\
                    eta_l0 = { dist = \"log_normal\", median = 1.0, sigma_log = 0.05 }\n";
        let c = Campaign::from_toml("c.toml", text).expect("a valid campaign");
        let rows: Vec<RunRow> = (0..2)
            .map(|id| RunRow {
                inputs: c.inputs(id, None),
                status: RunStatus::Error,
                success: false,
                reason: Some("not flown".into()),
                outcome: (id == 1).then(|| FlightOutcome::new(&c.flight)),
            })
            .collect();
        let t = rows_table(&c, &rows);
        let written: Vec<&str> = t.columns().iter().map(|(n, _)| n.as_str()).collect();
        let quantities = ["eta_l0", "initial_speed_mps"];
        let expected: Vec<&str> = HEAD
            .iter()
            .map(|c| c.name)
            .chain(quantities)
            .chain(TAIL.iter().map(|c| c.name))
            .collect();
        assert_eq!(written, expected);
        assert_eq!(t.rows(), 2);
    }
}

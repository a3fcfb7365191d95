//! The tables of one flight as the campaign's writers and the command line write them
//! (`summary.parquet`, `replans.parquet`, `history.parquet`), each column named by its
//! constant in `reentry_schema::flight` and written in that list's order. The simulation
//! returns values; tables are made here.

use crate::results::Table;
use crate::simulation::{FlightOutcome, History, ReplanRecord};
use crate::trajectory::replan::Recovery;
use reentry_schema::flight::{replans as rp, summary as sm};
use reentry_schema::run::Column;

/// One value as a one-row f64 column `c` of `t`.
fn one(t: &mut Table, c: Column, x: f64) {
    t.f64(c.name, vec![x]);
}

/// The one-row summary of `o` ([`reentry_schema::flight::summary::COLUMNS`]).
pub fn summary_table(o: &FlightOutcome) -> Table {
    let mut t = Table::default();
    one(&mut t, sm::FINAL_TIME_S, o.final_time_s);
    one(&mut t, sm::REFERENCE_FINAL_TIME_S, o.reference_final_time_s);
    t.str(sm::STATUS.name, vec![o.status.as_str().to_string()]);
    t.str(sm::REASON.name, vec![o.status.reason()]);
    let e = &o.terminal;
    one(&mut t, sm::FINAL_ALTITUDE_ERROR_M, e.altitude_m);
    one(&mut t, sm::FINAL_POSITION_ERROR_M, e.position_m);
    one(&mut t, sm::FINAL_SPEED_ERROR_MPS, e.speed_mps);
    one(&mut t, sm::FINAL_FLIGHT_PATH_ERROR_DEG, e.flight_path_deg);
    one(&mut t, sm::FINAL_HEADING_ERROR_DEG, e.heading_deg);
    one(&mut t, sm::TARGET_MISS_M, o.target_miss_m);
    let p = &o.path;
    one(&mut t, sm::MAX_HEAT_RATE_W_M2, p.max_heat_rate_w_m2);
    one(
        &mut t,
        sm::MAX_DYNAMIC_PRESSURE_PA,
        p.max_dynamic_pressure_pa,
    );
    one(&mut t, sm::MAX_LOAD_FACTOR, p.max_load_factor);
    one(&mut t, sm::HEAT_RATE_VIOLATION_S, p.heat_rate_violation_s);
    one(
        &mut t,
        sm::DYNAMIC_PRESSURE_VIOLATION_S,
        p.dynamic_pressure_violation_s,
    );
    one(
        &mut t,
        sm::LOAD_FACTOR_VIOLATION_S,
        p.load_factor_violation_s,
    );
    one(&mut t, sm::ALPHA_VIOLATION_S, p.alpha_violation_s);
    one(&mut t, sm::BETA_VIOLATION_S, p.beta_violation_s);
    one(&mut t, sm::BANK_VIOLATION_S, p.bank_violation_s);
    one(&mut t, sm::ALPHA_MIN_DEG, p.alpha_min_rad.to_degrees());
    one(&mut t, sm::ALPHA_MAX_DEG, p.alpha_max_rad.to_degrees());
    one(
        &mut t,
        sm::BETA_MAX_ABS_DEG,
        p.beta_max_abs_rad.to_degrees(),
    );
    one(
        &mut t,
        sm::BANK_MAX_ABS_DEG,
        p.bank_max_abs_rad.to_degrees(),
    );
    for (i, (std, max)) in sm::ATTITUDE_ERRORS.into_iter().enumerate() {
        one(&mut t, std, o.attitude_error_std_deg[i]);
        one(&mut t, max, o.attitude_error_max_deg[i]);
    }
    one(&mut t, sm::CL_ERROR_SNAPSHOT_PCT, o.cl_error_snapshot_pct);
    one(&mut t, sm::CD_ERROR_SNAPSHOT_PCT, o.cd_error_snapshot_pct);
    one(&mut t, sm::CL_ERROR_END_PCT, o.cl_error_end_pct);
    one(&mut t, sm::CD_ERROR_END_PCT, o.cd_error_end_pct);
    let truth = o.truth_eta.to_array();
    for (i, (estimate, truth_col)) in sm::FACTORS.into_iter().enumerate() {
        one(&mut t, estimate, o.eta_estimate[i]);
        one(&mut t, truth_col, truth[i]);
    }
    let r = &o.replans;
    one(&mut t, sm::REPLAN_COUNT, r.len() as f64);
    one(
        &mut t,
        sm::REPLANS_ACCEPTED,
        r.iter().filter(|r| r.accepted).count() as f64,
    );
    one(&mut t, sm::REPLAN_WALL_S, o.replan_wall_s());
    one(
        &mut t,
        sm::REPLAN_ITERATIONS,
        r.iter().map(|r| r.iterations as f64).sum(),
    );
    one(
        &mut t,
        sm::REPLAN_DELAY_S,
        r.iter()
            .map(|r| r.delay_s)
            .fold(0.0, |a, b| if b.is_nan() { a } else { a + b }),
    );
    one(&mut t, sm::FILTER_REJECTED, o.filter_rejected as f64);
    one(&mut t, sm::COMMAND_RESEEDS, o.command_reseeds as f64);
    one(&mut t, sm::COMMAND_LIMITED_S, o.command_limited_s);
    one(&mut t, sm::PATH_GUARD_S, o.path_guard_s);
    one(&mut t, sm::RUN_WALL_S, o.wall_s);
    t
}

/// The replans `r`, one row each ([`reentry_schema::flight::replans::COLUMNS`]).
pub fn replan_table(r: &[ReplanRecord]) -> Table {
    let col = |f: &dyn Fn(&ReplanRecord) -> f64| r.iter().map(f).collect::<Vec<f64>>();
    let rec = |f: &dyn Fn(&Recovery) -> f64| col(&|x| x.recovery.as_ref().map_or(f64::NAN, f));
    let mut t = Table::default();
    t.f64(rp::START_S.name, col(&|x| x.start_s));
    t.f64(rp::WALL_S.name, col(&|x| x.wall_s));
    t.f64(rp::ITERATIONS.name, col(&|x| x.iterations as f64));
    t.bool(rp::ACCEPTED.name, r.iter().map(|x| x.accepted).collect());
    t.str(
        rp::STATUS.name,
        r.iter().map(|x| x.status.as_str().to_string()).collect(),
    );
    t.f64(rp::SWITCH_S.name, col(&|x| x.switch_s));
    t.f64(rp::DELAY_S.name, col(&|x| x.delay_s));
    t.f64(rp::PLANNED_MISS_M.name, col(&|x| x.planned_miss_m));
    t.f64(rp::FINAL_TIME_S.name, col(&|x| x.final_time_s));
    t.f64(
        rp::START_PATH_EXCESS_PCT.name,
        rec(&|r| 100.0 * r.start_excess),
    );
    t.f64(
        rp::PLANNED_PATH_EXCESS_PCT.name,
        rec(&|r| 100.0 * r.planned_max_excess),
    );
    t.f64(rp::RECOVERED_AFTER_S.name, rec(&|r| r.recovered_after_s));
    t.f64(rp::FLOWN_PATH_EXCESS_PCT.name, col(&|x| x.flown_excess_pct));
    t.str(
        rp::PATH.name,
        r.iter().map(|x| x.path.as_str().to_string()).collect(),
    );
    t.str(rp::NOTE.name, r.iter().map(|x| x.note.clone()).collect());
    t
}

/// The time history `h` ([`reentry_schema::flight::history::COLUMNS`]).
pub fn history_table(h: &History) -> Table {
    let mut t = Table::default();
    for (name, c) in h.columns() {
        t.f64(name, c.to_vec());
    }
    t
}

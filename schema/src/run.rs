//! The run table: one row per run of a campaign (docs/results.md). Its fixed columns are
//! [`HEAD`], then one f64 column per dispersed quantity (sorted by name), then [`TAIL`].

/// A column's Arrow/Parquet type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Unsigned 64-bit integer, never null.
    U64,
    /// 64-bit float, never null (NaN where a value does not exist).
    F64,
    /// Boolean, never null.
    Bool,
    /// UTF-8 string, never null.
    Str,
    /// UTF-8 string, null where a value does not exist.
    OptStr,
    /// List of UTF-8 strings (Arrow List<Utf8>), never null; empty where there is none.
    StrList,
    /// List of 64-bit floats (Arrow List<Float64>), never null; empty where there is none.
    F64List,
}

/// One column of the run table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column {
    /// The name in the files (units as its suffix: `_m`, `_mps`, `_deg`, `_s`, `_pct`).
    pub name: &'static str,
    /// Its type.
    pub kind: Kind,
    /// What it holds.
    pub doc: &'static str,
}

columns! {
    HEAD;
    RUN_ID: U64 = "run_id", "0…runs−1";
    SEED: U64 = "seed", "seed of the run's sensor noise";
    STATUS: Str = "status", "`ok`, `failed` or `error` (RunStatus)";
    SUCCESS: Bool = "success", "`ok` and every `[success]` criterion met";
    REASON: OptStr = "reason", "why not ok, or which criterion failed; null for a success";
}

columns! {
    TAIL;
    FAILURE_APPLIED: Bool = "failure_applied", "the run had an actuator failure";
    FINAL_TIME_S: F64 = "final_time_s", "end of the run, s";
    FINAL_ALTITUDE_ERROR_M: F64 = "final_altitude_error_m", "truth − active reference's final point at its final time, m";
    FINAL_POSITION_ERROR_M: F64 = "final_position_error_m", "great-circle distance at the reference's final radius, m";
    FINAL_EAST_ERROR_M: F64 = "final_east_error_m", "east component of that distance, m";
    FINAL_NORTH_ERROR_M: F64 = "final_north_error_m", "north component of that distance, m";
    FINAL_SPEED_ERROR_MPS: F64 = "final_speed_error_mps", "speed error at the final time, m/s";
    FINAL_FLIGHT_PATH_ERROR_DEG: F64 = "final_flight_path_error_deg", "flight-path-angle error at the final time, deg";
    FINAL_HEADING_ERROR_DEG: F64 = "final_heading_error_deg", "heading error at the final time, deg";
    TARGET_MISS_M: F64 = "target_miss_m", "distance of the final point from the replan target, m (NaN without replanning)";
    MAX_HEAT_RATE_W_M2: F64 = "max_heat_rate_w_m2", "largest stagnation heat rate, W/m²";
    MAX_DYNAMIC_PRESSURE_PA: F64 = "max_dynamic_pressure_pa", "largest dynamic pressure, Pa";
    MAX_LOAD_FACTOR: F64 = "max_load_factor", "largest load factor";
    HEAT_RATE_VIOLATION_S: F64 = "heat_rate_violation_s", "time above the heating limit, s";
    DYNAMIC_PRESSURE_VIOLATION_S: F64 = "dynamic_pressure_violation_s", "time above the dynamic-pressure limit, s";
    LOAD_FACTOR_VIOLATION_S: F64 = "load_factor_violation_s", "time above the load-factor limit, s";
    HEAT_RATE_EXCESS_PCT: F64 = "heat_rate_excess_pct", "largest heat rate over the vehicle's limit, % of it (negative: the margin left)";
    DYNAMIC_PRESSURE_EXCESS_PCT: F64 = "dynamic_pressure_excess_pct", "largest dynamic pressure over the vehicle's limit, % of it (negative: the margin left)";
    LOAD_FACTOR_EXCESS_PCT: F64 = "load_factor_excess_pct", "largest load factor over the vehicle's limit, % of it (negative: the margin left)";
    PATH_GUARD_S: F64 = "path_guard_s", "time the path guard held the flow-angle commands on its bounds, s";
    FLOW_ANGLE_VIOLATION_S: F64 = "flow_angle_violation_s", "time with α, β or σ outside its limits, s";
    ALPHA_MIN_DEG: F64 = "alpha_min_deg", "smallest angle of attack, deg";
    ALPHA_MAX_DEG: F64 = "alpha_max_deg", "largest angle of attack, deg";
    BANK_MAX_ABS_DEG: F64 = "bank_max_abs_deg", "largest |bank angle|, deg";
    ATTITUDE_ERROR_STD_DEG: F64 = "attitude_error_std_deg", "largest of the α, β, σ tracking-error standard deviations, deg";
    REPLAN_COUNT: F64 = "replan_count", "replans asked";
    REPLAN_WALL_S: F64 = "replan_wall_s", "total wall time of the replans, s";
    REPLAN_ITERATIONS: F64 = "replan_iterations", "total SCP iterations of the replans";
    REPLAN_STATUS: StrList = "replan_status", "each replan's ReplanStatus, in replan order; empty without replans";
    REPLAN_PATH: StrList = "replan_path", "each replan's ReplanPath, in replan order; empty without replans";
    REPLAN_EACH_WALL_S: F64List = "replan_each_wall_s", "each replan's wall time, s, in replan order; empty without replans";
    REPLAN_MAX_WALL_S: F64 = "replan_max_wall_s", "the longest replan of the run, s (0 without replans)";
    REPLAN_START_EXCESS_MAX_PCT: F64 = "replan_start_excess_max_pct", "largest path-limit excess a replan started from, % of the planning limit (NaN without a solved replan)";
    REPLAN_PLANNED_EXCESS_MAX_PCT: F64 = "replan_planned_excess_max_pct", "largest path-limit excess of an accepted replan's planned path, % of the planning limit (NaN without one)";
    CL_ERROR_SNAPSHOT_PCT: F64 = "cl_error_snapshot_pct", "estimated C_L error at the estimate snapshot time (`estimate_snapshot_s`), %";
    CD_ERROR_SNAPSHOT_PCT: F64 = "cd_error_snapshot_pct", "estimated C_D error at the estimate snapshot time (`estimate_snapshot_s`), %";
    RUN_WALL_S: F64 = "run_wall_s", "wall time of the run, s";
}

/// Whether `name` is one of the fixed columns (else a dispersed quantity's).
pub fn is_fixed(name: &str) -> bool {
    HEAD.iter().chain(TAIL).any(|c| c.name == name)
}

/// The dispersed-quantity columns among `names` (a file's columns), in their order.
pub fn dispersed<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    names
        .into_iter()
        .filter(|n| !is_fixed(n))
        .map(str::to_string)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_dispersed_columns_are_the_others() {
        let all: Vec<&str> = HEAD.iter().chain(TAIL).map(|c| c.name).collect();
        let mut sorted = all.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), all.len());
        assert_eq!(
            dispersed([
                "run_id",
                "eta_d0",
                "success",
                "initial_speed_mps",
                "run_wall_s"
            ]),
            ["eta_d0", "initial_speed_mps"]
        );
    }
}

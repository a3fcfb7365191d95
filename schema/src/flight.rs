//! The tables of one flight (`reentry fly`, `reentry replay`: `summary.parquet`,
//! `replans.parquet`, `history.parquet`) and of a planned reference (`reference.parquet` of
//! `reentry plan` and `reentry fly`), docs/simulation.md and docs/trajectory.md. A quantity
//! has one name in all of them: a state is `altitude_m`, `longitude_deg`, `flight_path_deg`
//! wherever it appears.

/// `summary.parquet`: one row per flight. A quantity the campaign's run table also holds has
/// the run table's name (`final_position_error_m`, `max_heat_rate_w_m2`,
/// `heat_rate_violation_s`, `cl_error_snapshot_pct`, …).
pub mod summary {
    use crate::run::{Column, Kind};

    columns! {
        COLUMNS;
        FINAL_TIME_S;
        REFERENCE_FINAL_TIME_S: F64 = "reference_final_time_s", "final time of the active reference, s";
        STATUS: Str = "status", "`ok` or `failed` (RunStatus)";
        REASON: Str = "reason", "why the flight ended where it did";
        FINAL_ALTITUDE_ERROR_M;
        FINAL_POSITION_ERROR_M;
        FINAL_SPEED_ERROR_MPS;
        FINAL_FLIGHT_PATH_ERROR_DEG;
        FINAL_HEADING_ERROR_DEG;
        TARGET_MISS_M;
        MAX_HEAT_RATE_W_M2;
        MAX_DYNAMIC_PRESSURE_PA;
        MAX_LOAD_FACTOR;
        HEAT_RATE_VIOLATION_S;
        DYNAMIC_PRESSURE_VIOLATION_S;
        LOAD_FACTOR_VIOLATION_S;
        ALPHA_VIOLATION_S: F64 = "alpha_violation_s", "time with α outside its limits, s";
        BETA_VIOLATION_S: F64 = "beta_violation_s", "time with β outside its limits, s";
        BANK_VIOLATION_S: F64 = "bank_violation_s", "time with σ outside its limits, s";
        ALPHA_MIN_DEG;
        ALPHA_MAX_DEG;
        BETA_MAX_ABS_DEG: F64 = "beta_max_abs_deg", "largest |sideslip|, deg";
        BANK_MAX_ABS_DEG;
        ALPHA_ERROR_STD_DEG: F64 = "alpha_error_std_deg", "standard deviation of the α tracking error, deg";
        ALPHA_ERROR_MAX_DEG: F64 = "alpha_error_max_deg", "largest |α tracking error|, deg";
        BETA_ERROR_STD_DEG: F64 = "beta_error_std_deg", "standard deviation of the β tracking error, deg";
        BETA_ERROR_MAX_DEG: F64 = "beta_error_max_deg", "largest |β tracking error|, deg";
        BANK_ERROR_STD_DEG: F64 = "bank_error_std_deg", "standard deviation of the σ tracking error, deg";
        BANK_ERROR_MAX_DEG: F64 = "bank_error_max_deg", "largest |σ tracking error|, deg";
        CL_ERROR_SNAPSHOT_PCT;
        CD_ERROR_SNAPSHOT_PCT;
        CL_ERROR_END_PCT: F64 = "cl_error_end_pct", "estimated C_L error at the end, %";
        CD_ERROR_END_PCT: F64 = "cd_error_end_pct", "estimated C_D error at the end, %";
        ETA_D0_ESTIMATE: F64 = "eta_d0_estimate", "final estimate of η_D0";
        ETA_D0_TRUTH: F64 = "eta_d0_truth", "the truth's η_D0";
        ETA_D1_ESTIMATE: F64 = "eta_d1_estimate", "final estimate of η_D1";
        ETA_D1_TRUTH: F64 = "eta_d1_truth", "the truth's η_D1";
        ETA_D2_ESTIMATE: F64 = "eta_d2_estimate", "final estimate of η_D2";
        ETA_D2_TRUTH: F64 = "eta_d2_truth", "the truth's η_D2";
        ETA_L0_ESTIMATE: F64 = "eta_l0_estimate", "final estimate of η_L0";
        ETA_L0_TRUTH: F64 = "eta_l0_truth", "the truth's η_L0";
        ETA_L1_ESTIMATE: F64 = "eta_l1_estimate", "final estimate of η_L1";
        ETA_L1_TRUTH: F64 = "eta_l1_truth", "the truth's η_L1";
        ETA_L2_ESTIMATE: F64 = "eta_l2_estimate", "final estimate of η_L2";
        ETA_L2_TRUTH: F64 = "eta_l2_truth", "the truth's η_L2";
        REPLAN_COUNT: F64 = "replan_count", "replans asked";
        REPLANS_ACCEPTED: F64 = "replans_accepted", "replans whose reference was flown";
        REPLAN_WALL_S: F64 = "replan_wall_s", "total wall time of the replans, s";
        REPLAN_ITERATIONS: F64 = "replan_iterations", "total SCP iterations of the replans";
        REPLAN_DELAY_S: F64 = "replan_delay_s", "total delay of the switches past their schedule, s";
        FILTER_REJECTED: F64 = "filter_rejected", "measurements the filter rejected";
        COMMAND_RESEEDS: F64 = "command_reseeds", "times the command model was reseeded";
        COMMAND_LIMITED_S: F64 = "command_limited_s", "time the command was rate- or box-limited, s";
        PATH_GUARD_S;
        RUN_WALL_S;
    }

    /// The tracking-error columns of α, β, σ: (standard deviation, largest).
    pub const ATTITUDE_ERRORS: [(Column, Column); 3] = [
        (ALPHA_ERROR_STD_DEG, ALPHA_ERROR_MAX_DEG),
        (BETA_ERROR_STD_DEG, BETA_ERROR_MAX_DEG),
        (BANK_ERROR_STD_DEG, BANK_ERROR_MAX_DEG),
    ];

    /// The coefficient-factor columns, (estimate, truth), in the factors' order
    /// (η_D0, η_D1, η_D2, η_L0, η_L1, η_L2).
    pub const FACTORS: [(Column, Column); 6] = [
        (ETA_D0_ESTIMATE, ETA_D0_TRUTH),
        (ETA_D1_ESTIMATE, ETA_D1_TRUTH),
        (ETA_D2_ESTIMATE, ETA_D2_TRUTH),
        (ETA_L0_ESTIMATE, ETA_L0_TRUTH),
        (ETA_L1_ESTIMATE, ETA_L1_TRUTH),
        (ETA_L2_ESTIMATE, ETA_L2_TRUTH),
    ];
}

/// `replans.parquet`: one row per replan of a flight.
pub mod replans {
    use crate::run::{Column, Kind};

    columns! {
        COLUMNS;
        START_S: F64 = "start_s", "when the replan was asked, s";
        WALL_S: F64 = "wall_s", "its wall time, s";
        ITERATIONS: F64 = "iterations", "SCP iterations of every solve it made";
        ACCEPTED: Bool = "accepted", "its reference was flown";
        STATUS: Str = "status", "ReplanStatus";
        SWITCH_S: F64 = "switch_s", "when its reference became the active one, s (NaN: never)";
        DELAY_S: F64 = "delay_s", "switch past its schedule, s";
        PLANNED_MISS_M: F64 = "planned_miss_m", "the plan's final distance from the target, m";
        FINAL_TIME_S: F64 = "final_time_s", "the plan's final time, s";
        START_PATH_EXCESS_PCT: F64 = "start_path_excess_pct", "largest path-limit excess at its start, % of the planning limit";
        PLANNED_PATH_EXCESS_PCT: F64 = "planned_path_excess_pct", "largest path-limit excess of the planned path, %";
        RECOVERED_AFTER_S: F64 = "recovered_after_s", "time after which the plan is within every limit, s";
        FLOWN_PATH_EXCESS_PCT: F64 = "flown_path_excess_pct", "largest path-limit excess flown while its reference was active, %";
        PATH: Str = "path", "ReplanPath";
        NOTE: Str = "note", "why, in a sentence";
    }
}

/// `history.parquet`: the flight sampled at `history_hz`.
pub mod history {
    use crate::run::{Column, Kind};

    columns! {
        COLUMNS;
        T_S: F64 = "t_s", "time, s";
        ALTITUDE_M: F64 = "altitude_m", "altitude, m";
        LONGITUDE_DEG: F64 = "longitude_deg", "longitude θ, deg";
        LATITUDE_DEG: F64 = "latitude_deg", "latitude φ, deg";
        SPEED_MPS: F64 = "speed_mps", "speed, m/s";
        FLIGHT_PATH_DEG: F64 = "flight_path_deg", "flight-path angle γ, deg";
        HEADING_DEG: F64 = "heading_deg", "heading ψ, deg";
        ALPHA_DEG: F64 = "alpha_deg", "angle of attack, deg";
        BETA_DEG: F64 = "beta_deg", "sideslip, deg";
        BANK_DEG: F64 = "bank_deg", "bank angle, deg";
        OMEGA_X_DEG_S: F64 = "omega_x_deg_s", "body rate about x, deg/s";
        OMEGA_Y_DEG_S: F64 = "omega_y_deg_s", "body rate about y, deg/s";
        OMEGA_Z_DEG_S: F64 = "omega_z_deg_s", "body rate about z, deg/s";
        REF_ALTITUDE_M: F64 = "ref_altitude_m", "the active reference's altitude, m";
        REF_LONGITUDE_DEG: F64 = "ref_longitude_deg", "its longitude, deg";
        REF_LATITUDE_DEG: F64 = "ref_latitude_deg", "its latitude, deg";
        REF_SPEED_MPS: F64 = "ref_speed_mps", "its speed, m/s";
        REF_FLIGHT_PATH_DEG: F64 = "ref_flight_path_deg", "its flight-path angle, deg";
        REF_HEADING_DEG: F64 = "ref_heading_deg", "its heading, deg";
        REF_ALPHA_DEG: F64 = "ref_alpha_deg", "its angle of attack, deg";
        REF_BANK_DEG: F64 = "ref_bank_deg", "its bank angle, deg";
        CMD_ALPHA_DEG: F64 = "cmd_alpha_deg", "commanded angle of attack, deg";
        CMD_BETA_DEG: F64 = "cmd_beta_deg", "commanded sideslip, deg";
        CMD_BANK_DEG: F64 = "cmd_bank_deg", "commanded bank angle, deg";
        ALTITUDE_ERROR_M: F64 = "altitude_error_m", "truth − reference altitude, m";
        POSITION_ERROR_M: F64 = "position_error_m", "great-circle distance from the reference, m";
        SPEED_ERROR_MPS: F64 = "speed_error_mps", "speed error, m/s";
        FLIGHT_PATH_ERROR_DEG: F64 = "flight_path_error_deg", "flight-path-angle error, deg";
        HEADING_ERROR_DEG: F64 = "heading_error_deg", "heading error, deg";
        GUIDANCE_MX_N_M: F64 = "guidance_mx_n_m", "guidance moment about x, N·m";
        GUIDANCE_MY_N_M: F64 = "guidance_my_n_m", "guidance moment about y, N·m";
        GUIDANCE_MZ_N_M: F64 = "guidance_mz_n_m", "guidance moment about z, N·m";
        CONTROL_MX_N_M: F64 = "control_mx_n_m", "attitude-control moment about x, N·m";
        CONTROL_MY_N_M: F64 = "control_my_n_m", "attitude-control moment about y, N·m";
        CONTROL_MZ_N_M: F64 = "control_mz_n_m", "attitude-control moment about z, N·m";
        DEFLECTION_ROLL_DEG: F64 = "deflection_roll_deg", "roll actuator deflection, deg";
        DEFLECTION_PITCH_DEG: F64 = "deflection_pitch_deg", "pitch actuator deflection, deg";
        DEFLECTION_YAW_DEG: F64 = "deflection_yaw_deg", "yaw actuator deflection, deg";
        ETA_D0: F64 = "eta_d0", "estimate of η_D0";
        ETA_D1: F64 = "eta_d1", "estimate of η_D1";
        ETA_D2: F64 = "eta_d2", "estimate of η_D2";
        ETA_L0: F64 = "eta_l0", "estimate of η_L0";
        ETA_L1: F64 = "eta_l1", "estimate of η_L1";
        ETA_L2: F64 = "eta_l2", "estimate of η_L2";
        CL_ERROR_PCT: F64 = "cl_error_pct", "estimated C_L error, % of the truth's";
        CD_ERROR_PCT: F64 = "cd_error_pct", "estimated C_D error, % of the truth's";
        HEAT_RATE_W_M2: F64 = "heat_rate_w_m2", "the truth's stagnation heat rate, W/m²";
        DYNAMIC_PRESSURE_PA: F64 = "dynamic_pressure_pa", "the truth's dynamic pressure, Pa";
        LOAD_FACTOR: F64 = "load_factor", "the truth's load factor";
    }

    /// The coefficient-factor estimates, in the factors' order.
    pub const FACTORS: [Column; 6] = [ETA_D0, ETA_D1, ETA_D2, ETA_L0, ETA_L1, ETA_L2];
}

/// `reference.parquet`: a planned reference at its boundary and collocation points. Its states
/// are the history's columns (one name per quantity); the radius, the moments and the path
/// quantities of the plan are its own.
pub mod reference {
    use super::history as h;
    use crate::run::{Column, Kind};

    columns! {
        OWN;
        R_M: F64 = "r_m", "radius, m";
        MOMENT_X_N_M: F64 = "moment_x_n_m", "planned moment about x, N·m";
        MOMENT_Y_N_M: F64 = "moment_y_n_m", "planned moment about y, N·m";
        MOMENT_Z_N_M: F64 = "moment_z_n_m", "planned moment about z, N·m";
        HEAT_RATE_W_M2: F64 = "heat_rate_w_m2", "stagnation heat rate with the plan's factors, W/m²";
        DYNAMIC_PRESSURE_PA: F64 = "dynamic_pressure_pa", "dynamic pressure, Pa";
        LOAD_FACTOR: F64 = "load_factor", "load factor";
    }

    pub use h::{ALTITUDE_M, T_S};

    /// The 12 states in the model's order (eq. 21): the radius in m, the angles and rates in
    /// degrees.
    pub const STATES: [Column; 12] = [
        R_M,
        h::LONGITUDE_DEG,
        h::LATITUDE_DEG,
        h::SPEED_MPS,
        h::FLIGHT_PATH_DEG,
        h::HEADING_DEG,
        h::ALPHA_DEG,
        h::BETA_DEG,
        h::BANK_DEG,
        h::OMEGA_X_DEG_S,
        h::OMEGA_Y_DEG_S,
        h::OMEGA_Z_DEG_S,
    ];

    /// The planned moments.
    pub const MOMENTS: [Column; 3] = [MOMENT_X_N_M, MOMENT_Y_N_M, MOMENT_Z_N_M];

    /// The columns in file order: time, radius, altitude, the other states, the moments, the
    /// path quantities.
    pub const COLUMNS: [Column; 20] = {
        let mut c = [T_S; 20];
        c[1] = R_M;
        c[2] = ALTITUDE_M;
        let mut i = 1;
        while i < 12 {
            c[2 + i] = STATES[i];
            i += 1;
        }
        c[14] = MOMENTS[0];
        c[15] = MOMENTS[1];
        c[16] = MOMENTS[2];
        c[17] = HEAT_RATE_W_M2;
        c[18] = DYNAMIC_PRESSURE_PA;
        c[19] = LOAD_FACTOR;
        c
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_flight_table_has_unique_names() {
        for list in [
            summary::COLUMNS,
            replans::COLUMNS,
            history::COLUMNS,
            &reference::COLUMNS,
        ] {
            let mut names: Vec<&str> = list.iter().map(|c| c.name).collect();
            let n = names.len();
            names.sort();
            names.dedup();
            assert_eq!(names.len(), n);
        }
    }

    #[test]
    fn a_quantity_in_two_tables_has_one_name() {
        // The states the history and the reference share.
        let h: Vec<&str> = history::COLUMNS.iter().map(|c| c.name).collect();
        for c in reference::STATES.iter().skip(1) {
            assert!(h.contains(&c.name), "{} not in the history", c.name);
        }
    }
}

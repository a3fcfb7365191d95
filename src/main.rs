//! The `reentry` command line.

use clap::{Parser, Subcommand};
use reentry::dynamics::EntryState;
use reentry::dynamics::open_loop::{OpenLoopSettings, fly_constant_attitude};
use reentry::estimation::experiment::{Experiment, history_table};
use reentry::trajectory::mission::{Mission, reference_table};
use reentry::vehicle::{CoeffFactors, Vehicle};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "reentry",
    version,
    about = "Monte Carlo campaigns of closed-loop re-entry IGC"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fly the 3-DOF point-mass model open loop at constant AOA and bank from the paper's
    /// initial state (60 km, 0°/0°, 6400 m/s, γ = 0°, heading 90°) down to a final altitude.
    Simulate {
        /// Constant angle of attack, deg.
        #[arg(long, default_value_t = 15.0, allow_negative_numbers = true)]
        alpha_deg: f64,
        /// Constant bank angle, deg (positive turns right).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        bank_deg: f64,
        /// The flight ends when the altitude falls through this, m.
        #[arg(long, default_value_t = 24_000.0)]
        final_altitude_m: f64,
        /// Integration step, s.
        #[arg(long, default_value_t = 0.1)]
        dt_s: f64,
        /// Give up after this flight time, s.
        #[arg(long, default_value_t = 5000.0)]
        max_time_s: f64,
        /// Vehicle overrides (TOML with the fields of docs/vehicle.md).
        #[arg(long)]
        vehicle: Option<PathBuf>,
    },
    /// Generate a mission's reference trajectory by the Gauss pseudospectral method (3-DOF
    /// optimum, then the 12-state problem with moments as controls); writes
    /// OUT/reference.parquet and OUT/plan.json.
    Plan {
        /// Mission TOML (see campaigns/paper_offline.toml).
        mission: PathBuf,
        /// Output directory.
        #[arg(long, default_value = "results/plan")]
        out: PathBuf,
    },
    /// Run the UKF coefficient estimator on its own: the paper's coefficient-error case
    /// (C_D +10 %, C_L0 −20 %) flown open loop along a glide α/σ schedule with noisy
    /// navigation measurements; writes the estimate history to OUT/estimate.parquet.
    Estimate {
        /// Seed of the measurement noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Flight duration, s.
        #[arg(long, default_value_t = 150.0)]
        duration_s: f64,
        /// Position measurement noise (1σ per axis), m.
        #[arg(long, default_value_t = 10.0)]
        position_sigma_m: f64,
        /// Speed measurement noise (1σ), m/s.
        #[arg(long, default_value_t = 0.1)]
        speed_sigma_mps: f64,
        /// Output directory.
        #[arg(long, default_value = "results/estimate")]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("error: {msg}");
            ExitCode::FAILURE
        }
    }
}

fn load_vehicle(path: Option<&PathBuf>) -> Result<Vehicle, String> {
    match path {
        None => Ok(Vehicle::default()),
        Some(p) => {
            let name = p.display().to_string();
            let text =
                std::fs::read_to_string(p).map_err(|e| format!("cannot read {name}: {e}"))?;
            Vehicle::from_toml(&name, &text).map_err(|e| e.to_string())
        }
    }
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Simulate {
            alpha_deg,
            bank_deg,
            final_altitude_m,
            dt_s,
            max_time_s,
            vehicle,
        } => {
            let vehicle = load_vehicle(vehicle.as_ref())?;
            for (name, v) in [("--dt-s", dt_s), ("--max-time-s", max_time_s)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(format!("{name} must be a positive number, got {v}"));
                }
            }
            let settings = OpenLoopSettings {
                alpha_rad: alpha_deg.to_radians(),
                sigma_rad: bank_deg.to_radians(),
                dt_s,
                final_altitude_m,
                max_time_s,
            };
            let flight = fly_constant_attitude(
                &vehicle,
                &EntryState::default(),
                &CoeffFactors::NOMINAL,
                &settings,
            );
            let f = &flight.final_state;
            if flight.reached_final_altitude {
                println!(
                    "reached {final_altitude_m:.0} m after {:.2} s",
                    flight.time_s
                );
            } else {
                println!(
                    "did not reach {final_altitude_m:.0} m within {:.0} s (altitude {:.0} m)",
                    flight.time_s, f.altitude_m
                );
            }
            println!("final speed          {:10.2} m/s", f.speed_mps);
            println!("final longitude      {:10.4} deg", f.longitude_deg);
            println!("final latitude       {:10.4} deg", f.latitude_deg);
            println!("final flight path    {:10.4} deg", f.flight_path_deg);
            println!("final heading        {:10.4} deg", f.heading_deg);
            println!(
                "max heating rate     {:10.1} kW/m^2",
                flight.max_heat_rate_w_m2 / 1e3
            );
            println!(
                "max dynamic pressure {:10.1} kPa",
                flight.max_dynamic_pressure_pa / 1e3
            );
            println!("max load factor      {:10.3} g0", flight.max_load_factor);
            Ok(())
        }
        Command::Plan { mission, out } => {
            let name = mission.display().to_string();
            let text = std::fs::read_to_string(&mission)
                .map_err(|e| format!("cannot read {name}: {e}"))?;
            let m = Mission::from_toml(&name, &text).map_err(|e| e.to_string())?;
            let plan = m.plan().map_err(|e| format!("{name}: {e}"))?;
            let (table, summary) = reference_table(&m, &plan);
            std::fs::create_dir_all(&out)
                .map_err(|e| format!("cannot create {}: {e}", out.display()))?;
            let path = out.join("reference.parquet");
            table
                .write_parquet(
                    &path,
                    &[
                        ("reentry_version", env!("CARGO_PKG_VERSION").to_string()),
                        ("mission", text.clone()),
                        ("status", summary.status.clone()),
                    ],
                )
                .map_err(|e| e.to_string())?;
            let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
            let jpath = out.join("plan.json");
            std::fs::write(&jpath, json + "\n")
                .map_err(|e| format!("cannot write {}: {e}", jpath.display()))?;
            println!(
                "{}: {} iterations ({} 3-DOF), {:.2} s; final {:.4}° N {:.4}° E, {:.1} m, {:.2} m/s, γ {:.3}° at {:.1} s",
                summary.status,
                summary.iterations,
                summary.iterations_3dof,
                summary.solve_wall_s,
                summary.final_lat_deg,
                summary.final_lon_deg,
                summary.final_altitude_m,
                summary.final_speed_mps,
                summary.final_gamma_deg,
                summary.final_time_s
            );
            println!(
                "max heating {:.1} kW/m², dynamic pressure {:.1} kPa, load factor {:.3}",
                summary.max_heat_rate_w_m2 / 1e3,
                summary.max_dynamic_pressure_pa / 1e3,
                summary.max_load_factor
            );
            println!("wrote {} and {}", path.display(), jpath.display());
            if summary.status != "converged" {
                return Err(format!(
                    "{name}: the planner did not converge ({})",
                    summary.message
                ));
            }
            Ok(())
        }
        Command::Estimate {
            seed,
            duration_s,
            position_sigma_m,
            speed_sigma_mps,
            out,
        } => {
            let mut exp = Experiment::paper_case(seed);
            exp.duration_s = duration_s;
            exp.estimator.position_sigma_m = position_sigma_m;
            exp.estimator.speed_sigma_mps = speed_sigma_mps;
            if !(duration_s.is_finite() && duration_s >= 1.0) {
                return Err(format!(
                    "--duration-s must be at least 1 s, got {duration_s}"
                ));
            }
            exp.estimator
                .validate()
                .map_err(|e| format!("estimator setting {e}"))?;
            let rec = exp.run();
            std::fs::create_dir_all(&out)
                .map_err(|e| format!("cannot create {}: {e}", out.display()))?;
            let path = out.join("estimate.parquet");
            history_table(&rec)
                .write_parquet(
                    &path,
                    &[
                        ("reentry_version", env!("CARGO_PKG_VERSION").to_string()),
                        ("seed", seed.to_string()),
                        (
                            "case",
                            "paper coefficient error: eta_D = 1.1, eta_L0 = 0.8".into(),
                        ),
                    ],
                )
                .map_err(|e| e.to_string())?;
            let worst = rec
                .iter()
                .filter(|r| r.t_s >= 70.0)
                .fold((0.0f64, 0.0f64), |a, r| {
                    (a.0.max(r.cl_error_pct()), a.1.max(r.cd_error_pct()))
                });
            for t in [70.0, 100.0] {
                if let Some(r) = rec.iter().find(|r| (r.t_s - t).abs() < 1e-6) {
                    println!(
                        "t = {t:5.1} s: C_L error {:.3} %, C_D error {:.3} %",
                        r.cl_error_pct(),
                        r.cd_error_pct()
                    );
                }
            }
            println!(
                "worst after 70 s: C_L {:.3} %, C_D {:.3} %",
                worst.0, worst.1
            );
            if let Some(r) = rec.last() {
                let names = ["eta_D0", "eta_D1", "eta_D2", "eta_L0", "eta_L1", "eta_L2"];
                let truth = exp.truth_eta.to_array();
                for i in 0..6 {
                    println!(
                        "{:7} {:.4} ± {:.4} (truth {:.2})",
                        names[i], r.eta[i], r.eta_std[i], truth[i]
                    );
                }
            }
            println!("wrote {} ({} rows)", path.display(), rec.len());
            Ok(())
        }
    }
}

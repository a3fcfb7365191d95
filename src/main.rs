//! The `reentry` command line.

use clap::{Parser, Subcommand};
use reentry::dynamics::EntryState;
use reentry::dynamics::open_loop::{OpenLoopSettings, fly_constant_attitude};
use reentry::estimation::experiment::{Experiment, history_table};
use reentry::trajectory::mission::{Mission, reference_table};
use reentry::vehicle::{CoeffFactors, Vehicle};
use std::path::PathBuf;
use std::process::ExitCode;

/// Why a command stopped before its end.
enum Stop {
    /// An error, reported in one sentence on stderr.
    Error(String),
    /// Standard output was closed (`reentry summarize DIR | head -1`): stop quietly, as Unix
    /// tools do. Everything written to files before is complete.
    Closed,
}

impl From<String> for Stop {
    fn from(message: String) -> Self {
        Stop::Error(message)
    }
}

fn stdout_failed(e: std::io::Error) -> Stop {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Stop::Closed
    } else {
        Stop::Error(format!("cannot write to standard output: {e}"))
    }
}

/// `println!` that stops the command (with [`Stop::Closed`] on a closed pipe) instead of
/// panicking when standard output cannot be written.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*).map_err(stdout_failed)?
    }};
}

/// `eprintln!` that never panics: a closed stderr leaves nothing to report to.
macro_rules! errln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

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
    /// Run a dispersion campaign: every run a full closed-loop flight, in parallel, one row per
    /// run in a Parquet dataset (OUT/part-*.parquet and a manifest; docs/results.md).
    Run {
        /// Campaign TOML (see campaigns/ and docs/campaigns.md).
        campaign: PathBuf,
        /// Output directory (default results/<campaign name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Run only shard K of N: the runs with id ≡ K (mod N).
        #[arg(long)]
        shard: Option<String>,
        /// Continue an interrupted campaign in OUT (refused if the campaign file changed).
        #[arg(long)]
        resume: bool,
        /// Test route to the failure paths: `panic:ID,nonfinite:ID,write:PART` (docs/campaigns.md).
        #[arg(long, hide = true)]
        inject_faults: Option<String>,
    },
    /// Summarize a campaign's results with polars: success rate with its Wilson interval,
    /// statuses, percentiles of terminal errors and replan time, violations, the ten worst runs
    /// and the dispersed quantities that drive misses and failures (docs/analysis.md).
    Summarize {
        /// Results directory (all part files of all shards).
        dir: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        /// Confidence of the success-rate interval.
        #[arg(long, default_value_t = 0.95)]
        confidence: f64,
    },
    /// The CI gate: fail (one sentence, non-zero exit) when the lower confidence bound of the
    /// success rate is below P, when any run has status error, or when the dataset is empty or
    /// incomplete for its campaign.
    Check {
        /// Results directory.
        dir: PathBuf,
        /// Required lower bound of the success rate, 0…1.
        #[arg(long)]
        min_success: f64,
        /// Confidence of the bound.
        #[arg(long, default_value_t = 0.95)]
        confidence: f64,
    },
    /// Draw a campaign's figures with plotters, each as PNG and SVG: terminal footprint with
    /// its 1σ/3σ ellipses, histograms and empirical CDFs of the terminal errors, replan wall
    /// time, success rate against the most influential dispersed quantity (docs/analysis.md).
    Plot {
        /// Results directory.
        dir: PathBuf,
        /// Output directory for the figures (default DIR/plots).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Confidence of the success-rate intervals.
        #[arg(long, default_value_t = 0.95)]
        confidence: f64,
    },
    /// Re-fly one run of a campaign from the campaign text stored in the dataset and the run's
    /// recorded inputs and seed; writes its full time history and figures and checks that its
    /// row equals the stored one (wall times aside); exits non-zero on a mismatch.
    Replay {
        /// Results directory.
        dir: PathBuf,
        /// Run id.
        #[arg(long)]
        run: u64,
        /// Output directory (default DIR/replay-run-ID).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Time-history sample rate, Hz.
        #[arg(long, default_value_t = 10.0)]
        history_hz: f64,
        /// Skip the PNG figures.
        #[arg(long)]
        no_plots: bool,
        /// Test route to the failure paths, as for `run`.
        #[arg(long, hide = true)]
        inject_faults: Option<String>,
    },
    /// Fly one closed-loop flight (truth 6-DOF, UKF, LQR guidance, sliding-mode attitude
    /// control, online replanning) along the mission's offline reference; writes
    /// OUT/summary.parquet, OUT/history.parquet, OUT/replans.parquet, OUT/reference.parquet
    /// and the figures OUT/errors.png and OUT/attitude.png.
    Fly {
        /// The paper's scenario: normal, coefficient-error or online-replan.
        #[arg(long, default_value = "normal")]
        scenario: String,
        /// Flight configuration TOML (fields of docs/simulation.md); replaces the scenario.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Mission of the offline reference (default: the paper's, as in
        /// campaigns/paper_offline.toml).
        #[arg(long)]
        mission: Option<PathBuf>,
        /// Seed of the sensor noise (overrides the configuration's).
        #[arg(long)]
        seed: Option<u64>,
        /// Output directory.
        #[arg(long, default_value = "results/fly")]
        out: PathBuf,
        /// Skip the PNG figures.
        #[arg(long)]
        no_plots: bool,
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
        Ok(()) | Err(Stop::Closed) => ExitCode::SUCCESS,
        Err(Stop::Error(msg)) => {
            errln!("error: {msg}");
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

fn run(cli: Cli) -> Result<(), Stop> {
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
                    return Err(Stop::Error(format!(
                        "{name} must be a positive number, got {v}"
                    )));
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
                outln!(
                    "reached {final_altitude_m:.0} m after {:.2} s",
                    flight.time_s
                );
            } else {
                outln!(
                    "did not reach {final_altitude_m:.0} m within {:.0} s (altitude {:.0} m)",
                    flight.time_s,
                    f.altitude_m
                );
            }
            outln!("final speed          {:10.2} m/s", f.speed_mps);
            outln!("final longitude      {:10.4} deg", f.longitude_deg);
            outln!("final latitude       {:10.4} deg", f.latitude_deg);
            outln!("final flight path    {:10.4} deg", f.flight_path_deg);
            outln!("final heading        {:10.4} deg", f.heading_deg);
            outln!(
                "max heating rate     {:10.1} kW/m^2",
                flight.max_heat_rate_w_m2 / 1e3
            );
            outln!(
                "max dynamic pressure {:10.1} kPa",
                flight.max_dynamic_pressure_pa / 1e3
            );
            outln!("max load factor      {:10.3} g0", flight.max_load_factor);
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
            outln!(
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
            outln!(
                "max heating {:.1} kW/m², dynamic pressure {:.1} kPa, load factor {:.3}",
                summary.max_heat_rate_w_m2 / 1e3,
                summary.max_dynamic_pressure_pa / 1e3,
                summary.max_load_factor
            );
            outln!("wrote {} and {}", path.display(), jpath.display());
            if summary.status != "converged" {
                return Err(Stop::Error(format!(
                    "{name}: the planner did not converge ({})",
                    summary.message
                )));
            }
            Ok(())
        }
        Command::Summarize {
            dir,
            json,
            confidence,
        } => summarize_cmd(&dir, json, confidence),
        Command::Check {
            dir,
            min_success,
            confidence,
        } => check_cmd(&dir, min_success, confidence),
        Command::Plot {
            dir,
            out,
            confidence,
        } => plot_cmd(&dir, out, confidence),
        Command::Replay {
            dir,
            run,
            out,
            history_hz,
            no_plots,
            inject_faults,
        } => replay_cmd(
            &dir,
            run,
            out,
            history_hz,
            no_plots,
            &faults(inject_faults.as_deref())?,
        ),
        Command::Run {
            campaign,
            out,
            threads,
            shard,
            resume,
            inject_faults,
        } => run_campaign_cmd(
            &campaign,
            out,
            threads,
            shard.as_deref(),
            resume,
            faults(inject_faults.as_deref())?,
        ),
        Command::Fly {
            scenario,
            config,
            mission,
            seed,
            out,
            no_plots,
        } => fly(
            &scenario,
            config.as_ref(),
            mission.as_ref(),
            seed,
            &out,
            no_plots,
        ),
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
                return Err(Stop::Error(format!(
                    "--duration-s must be at least 1 s, got {duration_s}"
                )));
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
                    outln!(
                        "t = {t:5.1} s: C_L error {:.3} %, C_D error {:.3} %",
                        r.cl_error_pct(),
                        r.cd_error_pct()
                    );
                }
            }
            outln!(
                "worst after 70 s: C_L {:.3} %, C_D {:.3} %",
                worst.0,
                worst.1
            );
            if let Some(r) = rec.last() {
                let names = ["eta_D0", "eta_D1", "eta_D2", "eta_L0", "eta_L1", "eta_L2"];
                let truth = exp.truth_eta.to_array();
                for i in 0..6 {
                    outln!(
                        "{:7} {:.4} ± {:.4} (truth {:.2})",
                        names[i],
                        r.eta[i],
                        r.eta_std[i],
                        truth[i]
                    );
                }
            }
            outln!("wrote {} ({} rows)", path.display(), rec.len());
            Ok(())
        }
    }
}

fn read(path: &PathBuf) -> Result<(String, String), String> {
    use std::io::Read as _;
    let name = path.display().to_string();
    let max = reentry::config::MAX_INPUT_BYTES;
    let f = std::fs::File::open(path).map_err(|e| format!("cannot read {name}: {e}"))?;
    // Read one byte past the bound rather than trust the size of a pipe or a device.
    let mut text = String::new();
    f.take(max as u64 + 1)
        .read_to_string(&mut text)
        .map_err(|e| format!("cannot read {name}: {e}"))?;
    if text.len() > max {
        return Err(format!(
            "{name}: larger than {max} bytes, the most an input file may hold"
        ));
    }
    Ok((name, text))
}

fn fly(
    scenario: &str,
    config: Option<&PathBuf>,
    mission: Option<&PathBuf>,
    seed: Option<u64>,
    out: &std::path::Path,
    no_plots: bool,
) -> Result<(), Stop> {
    use reentry::simulation::{FlightConfig, PaperScenario, fly};
    // Everything is read and validated before the (long) offline solve.
    let (m, mission_text) = match mission {
        Some(p) => {
            let (name, text) = read(p)?;
            (
                Mission::from_toml(&name, &text).map_err(|e| e.to_string())?,
                text,
            )
        }
        None => (
            Mission::default(),
            String::from("(built-in paper offline mission)"),
        ),
    };
    let (mut cfg, cfg_text, label) = match config {
        Some(p) => {
            let (name, text) = read(p)?;
            let c = FlightConfig::from_toml(&name, &text).map_err(|e| e.to_string())?;
            if c.vehicle != m.vehicle {
                return Err(Stop::Error(format!(
                    "{name}: its vehicle differs from the mission's; give both the same vehicle"
                )));
            }
            (c, text, name)
        }
        None => {
            let s = PaperScenario::from_name(scenario).ok_or_else(|| {
                format!(
                    "--scenario: unknown scenario `{scenario}` (normal, coefficient-error, online-replan)"
                )
            })?;
            let mut c = s.config();
            c.vehicle = m.vehicle;
            (c, String::new(), s.name().to_string())
        }
    };
    if let Some(s) = seed {
        cfg.seed = s;
    }
    cfg.validate()
        .map_err(|e| format!("flight configuration: {e}"))?;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;

    let plan = m.plan().map_err(|e| format!("offline reference: {e}"))?;
    if plan.reference.status != reentry::trajectory::Status::Converged {
        return Err(Stop::Error(format!(
            "offline reference: the planner did not converge ({})",
            plan.reference.message
        )));
    }
    outln!(
        "offline reference: {} iterations, {:.2} s, final time {:.1} s",
        plan.iterations(),
        plan.wall_s,
        plan.reference.tf_s
    );
    let o = fly(&cfg, &plan.reference, &m.eta).map_err(|e| format!("flight configuration: {e}"))?;

    let cfg_toml = toml::to_string(&cfg).map_err(|e| e.to_string())?;
    let meta = [
        ("reentry_version", env!("CARGO_PKG_VERSION").to_string()),
        ("scenario", label.clone()),
        ("flight_config", cfg_toml),
        ("flight_config_file", cfg_text),
        ("mission", mission_text),
        ("seed", cfg.seed.to_string()),
    ];
    let write = |t: &reentry::results::Table, file: &str| -> Result<std::path::PathBuf, String> {
        let p = out.join(file);
        t.write_parquet(&p, &meta).map_err(|e| e.to_string())?;
        Ok(p)
    };
    let mut written = vec![write(&o.summary_table(), "summary.parquet")?];
    written.push(write(&o.replan_table(), "replans.parquet")?);
    let (reference, _) = reference_table(&m, &plan);
    written.push(write(&reference, "reference.parquet")?);
    if let Some(h) = &o.history {
        let table = h.table();
        written.push(write(&table, "history.parquet")?);
        if !no_plots {
            let figs = reentry::results::plot::flight_figures(&table, out, &label)
                .map_err(|e| e.to_string())?;
            written.extend(figs);
        }
    }

    let te = &o.terminal;
    outln!(
        "{label}: {} at {:.1} s (reference ends at {:.1} s){}",
        o.status.as_str(),
        o.end_time_s,
        o.reference_final_time_s,
        match o.status.reason() {
            r if r.is_empty() => String::new(),
            r => format!(": {r}"),
        }
    );
    outln!(
        "terminal errors: altitude {:.1} m, position {:.1} m, speed {:.3} m/s, flight path {:.4} deg, heading {:.4} deg",
        te.altitude_m,
        te.position_m,
        te.speed_mps,
        te.flight_path_deg,
        te.heading_deg
    );
    let p = &o.path;
    outln!(
        "max heating {:.1} kW/m², dynamic pressure {:.1} kPa, load factor {:.3}; AOA {:.2}…{:.2} deg, |bank| ≤ {:.2} deg",
        p.heat_rate_max_w_m2 / 1e3,
        p.dynamic_pressure_max_pa / 1e3,
        p.load_factor_max,
        p.alpha_min_rad.to_degrees(),
        p.alpha_max_rad.to_degrees(),
        p.bank_max_abs_rad.to_degrees()
    );
    outln!(
        "attitude error std (AOA, sideslip, bank): {:.4} {:.4} {:.4} deg; C_L/C_D error at 100 s {:.3}/{:.3} %",
        o.attitude_error_std_deg[0],
        o.attitude_error_std_deg[1],
        o.attitude_error_std_deg[2],
        o.cl_error_100s_pct,
        o.cd_error_100s_pct
    );
    for r in &o.replans {
        outln!(
            "replan from {:.1} s: {} in {:.2} s ({} iterations), switched at {:.1} s (delay {:.2} s)",
            r.start_s,
            r.status,
            r.wall_s,
            r.iterations,
            r.switch_s,
            r.delay_s
        );
    }
    if cfg.replan.enabled() {
        outln!(
            "distance to the target at the end: {:.1} m",
            o.target_miss_m
        );
    }
    outln!("flight wall time {:.2} s", o.wall_s);
    for p in &written {
        outln!("wrote {}", p.display());
    }
    if o.status != reentry::simulation::FlightStatus::Completed {
        return Err(Stop::Error(format!(
            "{label}: the flight ended early: {}",
            o.status.reason()
        )));
    }
    Ok(())
}

/// The hidden `--inject-faults` option's faults (none without it).
fn faults(spec: Option<&str>) -> Result<reentry::campaign::runner::Faults, String> {
    spec.map_or(Ok(reentry::campaign::runner::Faults::none()), |s| {
        reentry::campaign::runner::Faults::parse(s)
    })
}

fn run_campaign_cmd(
    path: &PathBuf,
    out: Option<PathBuf>,
    threads: usize,
    shard: Option<&str>,
    resume: bool,
    faults: reentry::campaign::runner::Faults,
) -> Result<(), Stop> {
    use reentry::campaign::{Campaign, RunOptions, Shard, run_campaign};
    let (name, text) = read(path)?;
    let c = Campaign::from_toml(&name, &text).map_err(|e| e.to_string())?;
    let shard = match shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::ALL,
    };
    let out = out.unwrap_or_else(|| reentry::campaign::runner::default_out(&c));
    let opts = RunOptions {
        out: out.clone(),
        threads,
        shard,
        resume,
        progress: true,
        faults,
    };
    let s = run_campaign(&c, &text, &opts).map_err(|e| format!("{name}: {e}"))?;
    let rate = if s.flown > 0 {
        100.0 * s.successes as f64 / s.flown as f64
    } else {
        f64::NAN
    };
    outln!(
        "{}: {} runs in shard {}/{}, {} already done, {} flown: {} successes ({rate:.1} %), {} errors",
        c.name,
        s.runs_in_shard,
        shard.index,
        shard.count,
        s.already_done,
        s.flown,
        s.successes,
        s.errors
    );
    let fly_s = (s.wall_s - s.reference_wall_s).max(1e-9);
    outln!(
        "wall {:.1} s (offline reference {:.1} s), {:.2} runs/s",
        s.wall_s,
        s.reference_wall_s,
        s.flown as f64 / fly_s
    );
    outln!("results in {}", out.display());
    Ok(())
}

fn confidence_ok(c: f64) -> Result<(), String> {
    if c.is_finite() && c > 0.0 && c < 1.0 {
        Ok(())
    } else {
        Err(format!(
            "--confidence must lie strictly between 0 and 1, got {c}"
        ))
    }
}

fn summarize_cmd(dir: &std::path::Path, json: bool, confidence: f64) -> Result<(), Stop> {
    use reentry_analysis::{Results, summarize};
    confidence_ok(confidence)?;
    let r = Results::load(dir).map_err(|e| e.to_string())?;
    let s = summarize(&r, confidence).map_err(|e| e.to_string())?;
    if json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    outln!(
        "{} ({}): {} runs, {} missing; {} successes, rate {:.3}, {:.0} % Wilson interval [{:.3}, {:.3}]",
        if s.campaign.is_empty() {
            "?"
        } else {
            &s.campaign
        },
        dir.display(),
        s.runs,
        s.missing_runs,
        s.successes,
        s.success_rate,
        100.0 * s.confidence,
        s.success_interval.0,
        s.success_interval.1
    );
    for gap in &s.missing_shards {
        outln!("incomplete: {gap}");
    }
    if !s.duplicate_runs.is_empty() {
        outln!(
            "{} run ids are stored more than once (first: run {})",
            s.duplicate_runs.len(),
            s.duplicate_runs[0]
        );
    }
    outln!("statuses: {}", counts_line(&s.status_counts));
    outln!(
        "{:<26} {:>6} {:>12} {:>12} {:>12} {:>12}",
        "|value|",
        "n",
        "p50",
        "p90",
        "p99",
        "max"
    );
    for p in &s.percentiles {
        outln!(
            "{:<26} {:>6} {:>12.4} {:>12.4} {:>12.4} {:>12.4}",
            p.column,
            p.n,
            p.p50,
            p.p90,
            p.p99,
            p.max
        );
    }
    if let Some(rp) = &s.replans {
        outln!(
            "replans: {} asked, {} converged ({:.1} %), {} skipped; {}; wall time per replan p50 {:.3} s, p99 {:.3} s, max {:.3} s",
            rp.asked,
            rp.converged,
            if rp.asked == 0 {
                f64::NAN
            } else {
                100.0 * rp.converged as f64 / rp.asked as f64
            },
            rp.skipped,
            counts_line(&rp.status_counts),
            rp.wall_s.0,
            rp.wall_s.1,
            rp.wall_s.2
        );
    }
    let vc: Vec<String> = s
        .violation_counts
        .iter()
        .map(|(k, v)| format!("{k}: {v} runs"))
        .collect();
    outln!("violations: {}", vc.join(", "));
    outln!("worst runs by terminal position error:");
    for w in &s.worst {
        let inputs: Vec<String> = w
            .inputs
            .iter()
            .map(|(k, v)| format!("{k}={v:.4}"))
            .collect();
        outln!(
            "  run {:>6} {:<7} {:>12.1} m  {}",
            w.run_id,
            w.status,
            w.final_position_error_m,
            inputs.join(" ")
        );
    }
    outln!("drivers (Spearman rank correlation with position error, with failure):");
    for d in &s.drivers {
        outln!(
            "  {:<28} {:>7.3} {:>7.3}",
            d.quantity,
            d.rank_corr_position_error,
            d.rank_corr_failure
        );
    }
    Ok(())
}

/// "name count, name count, …".
fn counts_line(counts: &[(String, usize)]) -> String {
    let parts: Vec<String> = counts.iter().map(|(k, v)| format!("{k} {v}")).collect();
    parts.join(", ")
}

fn check_cmd(dir: &std::path::Path, min_success: f64, confidence: f64) -> Result<(), Stop> {
    use reentry_analysis::{Results, check, summarize};
    confidence_ok(confidence)?;
    if !(0.0..=1.0).contains(&min_success) {
        return Err(Stop::Error(format!(
            "--min-success must lie in [0, 1], got {min_success}"
        )));
    }
    let r = Results::load(dir).map_err(|e| e.to_string())?;
    if let Some(why) = check(&r, min_success, confidence).map_err(|e| e.to_string())? {
        return Err(Stop::Error(format!("check failed: {why}")));
    }
    let s = summarize(&r, confidence).map_err(|e| e.to_string())?;
    outln!(
        "check passed: {}/{} successes, {:.0} % lower bound {:.3} ≥ {min_success}, no errors, all {} runs present",
        s.successes,
        s.runs,
        100.0 * confidence,
        s.success_interval.0,
        s.runs
    );
    Ok(())
}

fn plot_cmd(dir: &std::path::Path, out: Option<PathBuf>, confidence: f64) -> Result<(), Stop> {
    use reentry_analysis::{Results, plot::campaign_figures, summarize};
    confidence_ok(confidence)?;
    let r = Results::load(dir).map_err(|e| e.to_string())?;
    let s = summarize(&r, confidence).map_err(|e| e.to_string())?;
    let out = out.unwrap_or_else(|| dir.join("plots"));
    let files = campaign_figures(&r, &s, &out).map_err(|e| e.to_string())?;
    for f in files {
        outln!("wrote {}", f.display());
    }
    Ok(())
}

/// The wall-time columns: no replay reproduces them.
const WALL_TIME_COLUMNS: [&str; 4] = [
    "run_wall_s",
    "replan_wall_s",
    "replan_each_wall_s",
    "replan_max_wall_s",
];

fn cells(t: &reentry::results::Table) -> Vec<(String, reentry_analysis::Cell)> {
    use reentry::results::Column;
    use reentry_analysis::Cell;
    t.columns()
        .iter()
        .filter_map(|(name, c)| {
            let cell = match c {
                Column::F64(v) => Cell::F64(*v.first()?),
                Column::U64(v) => Cell::U64(*v.first()?),
                Column::Bool(v) => Cell::Bool(*v.first()?),
                Column::Str(v) => Cell::Str(Some(v.first()?.clone())),
                Column::OptStr(v) => Cell::Str(v.first()?.clone()),
            };
            Some((name.clone(), cell))
        })
        .collect()
}

fn replay_cmd(
    dir: &std::path::Path,
    run_id: u64,
    out: Option<PathBuf>,
    history_hz: f64,
    no_plots: bool,
    faults: &reentry::campaign::runner::Faults,
) -> Result<(), Stop> {
    use reentry::campaign::Campaign;
    use reentry::campaign::runner::{replay_run, rows_table};
    use reentry_analysis::{Results, compare_rows};
    if !(history_hz.is_finite() && history_hz > 0.0) {
        return Err(Stop::Error(format!(
            "--history-hz must be a positive number, got {history_hz}"
        )));
    }
    let r = Results::load(dir).map_err(|e| e.to_string())?;
    let stored = r.row(run_id).map_err(|e| e.to_string())?.ok_or_else(|| {
        format!(
            "{}: no part file holds run {run_id} ({} runs stored)",
            dir.display(),
            r.frame.height()
        )
    })?;
    let (part, meta) = reentry::results::dataset::part_with_run(dir, run_id)
        .map_err(|e| e.to_string())?
        .ok_or_else(|| format!("{}: no part file holds run {run_id}", dir.display()))?;
    let get = |k: &str| meta.iter().find(|(n, _)| n == k).map(|(_, v)| v.as_str());
    let part_name = part.display().to_string();
    let text = get("campaign")
        .ok_or_else(|| format!("{part_name}: its metadata holds no campaign text"))?;
    let campaign = Campaign::from_toml(&format!("{part_name} (stored campaign)"), text)
        .map_err(|e| e.to_string())?;
    let written_by = get("reentry_version").unwrap_or("?");
    if written_by != env!("CARGO_PKG_VERSION") {
        errln!(
            "warning: {part_name} was written by reentry {written_by}, this is {}; a mismatch may come from the version",
            env!("CARGO_PKG_VERSION")
        );
    }
    let out = out.unwrap_or_else(|| dir.join(format!("replay-run-{run_id}")));
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;

    let plan = campaign
        .mission
        .plan()
        .map_err(|e| format!("offline reference: {e}"))?;
    if plan.reference.status != reentry::trajectory::Status::Converged {
        return Err(Stop::Error(format!(
            "offline reference: the planner did not converge ({})",
            plan.reference.message
        )));
    }
    let row = replay_run(
        &campaign,
        &plan.reference,
        &campaign.mission.eta,
        run_id,
        history_hz,
        faults,
    );
    let table = rows_table(&campaign.quantities(), std::slice::from_ref(&row));
    let meta = [
        ("reentry_version", env!("CARGO_PKG_VERSION").to_string()),
        ("campaign", text.to_string()),
        ("run_id", run_id.to_string()),
    ];
    let mut written = Vec::new();
    let mut write = |t: &reentry::results::Table, file: &str| -> Result<(), String> {
        let p = out.join(file);
        t.write_parquet(&p, &meta).map_err(|e| e.to_string())?;
        written.push(p);
        Ok(())
    };
    write(&table, "run.parquet")?;
    if let Some(o) = row.outcome() {
        write(&o.replan_table(), "replans.parquet")?;
        if let Some(h) = &o.history {
            let history = h.table();
            write(&history, "history.parquet")?;
            if !no_plots {
                let title = format!("{} run {run_id}", campaign.name);
                let figs = reentry::results::plot::flight_figures(&history, &out, &title)
                    .map_err(|e| e.to_string())?;
                written.extend(figs);
            }
        }
    }
    for p in &written {
        outln!("wrote {}", p.display());
    }
    let replayed = cells(&table);
    let mismatches = compare_rows(&stored, &replayed, &WALL_TIME_COLUMNS);
    let show = |c: &Option<reentry_analysis::Cell>| {
        c.as_ref()
            .map_or_else(|| "(absent)".to_string(), |c| c.to_string())
    };
    for m in &mismatches {
        outln!(
            "  {:<32} stored {:<24} replayed {}",
            m.column,
            show(&m.stored),
            show(&m.replayed)
        );
    }
    if !mismatches.is_empty() {
        let cols: Vec<&str> = mismatches.iter().map(|m| m.column.as_str()).collect();
        return Err(Stop::Error(format!(
            "replay of run {run_id} differs from the stored row of {} in {} column(s): {}",
            dir.display(),
            cols.len(),
            cols.join(", ")
        )));
    }
    let compared = replayed.len() - WALL_TIME_COLUMNS.len();
    outln!(
        "run {run_id} ({}, {}): all {compared} stored values reproduced exactly (wall times aside)",
        row.status(),
        if row.success() {
            "success"
        } else {
            "not a success"
        }
    );
    Ok(())
}

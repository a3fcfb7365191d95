//! `reentry fly`: one closed-loop flight along a mission's offline reference.

use crate::outln;
use crate::output::{Outcome, Stop, create_dir, metadata, read, write_history, write_table};
use reentry::input::Validate;
use reentry::simulation::{FlightConfig, FlightOutcome, FlightStatus, PaperScenario, fly};
use reentry::trajectory::mission::{Mission, reference_table};
use reentry::trajectory::planner::Plan;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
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
}

/// What a flight is flown from: the mission and its text, the configuration, its file's
/// text and the flight's label.
struct Inputs {
    mission: Mission,
    mission_text: String,
    config: FlightConfig,
    config_text: String,
    label: String,
}

pub fn run(a: Args) -> Outcome {
    // Everything is read and validated before the (long) offline solve.
    let inp = inputs(&a)?;
    create_dir(&a.out)?;
    let plan = inp
        .mission
        .reference()
        .map_err(|e| format!("offline reference: {e}"))?;
    outln!(
        "offline reference: {} iterations, {:.2} s, final time {:.1} s",
        plan.iterations(),
        plan.wall_s,
        plan.reference.tf_s
    );
    let o = fly(&inp.config, &plan.reference, &inp.mission.eta)
        .map_err(|e| format!("flight configuration: {e}"))?;
    let written = write(&inp, &plan, &o, &a.out, a.no_plots)?;
    report(&inp, &o)?;
    for p in &written {
        outln!("wrote {}", p.display());
    }
    if o.status != FlightStatus::Completed {
        return Err(Stop::Error(format!(
            "{}: the flight ended early: {}",
            inp.label,
            o.status.reason()
        )));
    }
    Ok(())
}

fn inputs(a: &Args) -> Result<Inputs, String> {
    let (mission, mission_text) = match &a.mission {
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
    let (mut config, config_text, label) = match &a.config {
        Some(p) => {
            let (name, text) = read(p)?;
            let c = FlightConfig::from_toml(&name, &text).map_err(|e| e.to_string())?;
            c.check_vehicle(&mission)
                .map_err(|e| format!("{name}: {e}"))?;
            c.validate_against(&mission).map_err(|e| {
                reentry::input::ConfigError::from_invalid(&name, &text, e).to_string()
            })?;
            (c, text, name)
        }
        None => {
            let s = PaperScenario::from_name(&a.scenario).ok_or_else(|| {
                format!(
                    "--scenario: unknown scenario `{}` (normal, coefficient-error, online-replan)",
                    a.scenario
                )
            })?;
            let mut c = s.config();
            c.vehicle = mission.vehicle;
            (c, String::new(), s.name().to_string())
        }
    };
    if let Some(s) = a.seed {
        config.seed = s;
    }
    config
        .validate()
        .map_err(|e| format!("flight configuration: {e}"))?;
    Ok(Inputs {
        mission,
        mission_text,
        config,
        config_text,
        label,
    })
}

fn write(
    inp: &Inputs,
    plan: &Plan,
    o: &FlightOutcome,
    out: &Path,
    no_plots: bool,
) -> Result<Vec<PathBuf>, String> {
    let cfg_toml = toml::to_string(&inp.config).map_err(|e| e.to_string())?;
    let meta = metadata(&[
        ("scenario", inp.label.clone()),
        ("flight_config", cfg_toml),
        ("flight_config_file", inp.config_text.clone()),
        ("mission", inp.mission_text.clone()),
        ("seed", inp.config.seed.to_string()),
    ]);
    let mut written = vec![write_table(
        &reentry::campaign::tables::summary_table(o),
        out,
        "summary.parquet",
        &meta,
    )?];
    written.push(write_table(
        &reentry::campaign::tables::replan_table(&o.replans),
        out,
        "replans.parquet",
        &meta,
    )?);
    let (reference, _) = reference_table(&inp.mission, plan);
    written.push(write_table(&reference, out, "reference.parquet", &meta)?);
    if let Some(h) = &o.history {
        let title = (!no_plots).then_some(inp.label.as_str());
        written.extend(write_history(h, &inp.config.vehicle, out, &meta, title)?);
    }
    Ok(written)
}

fn report(inp: &Inputs, o: &FlightOutcome) -> Outcome {
    let why = match o.status.reason() {
        r if r.is_empty() => String::new(),
        r => format!(": {r}"),
    };
    outln!(
        "{}: {} at {:.1} s (reference ends at {:.1} s){why}",
        inp.label,
        o.status.as_str(),
        o.final_time_s,
        o.reference_final_time_s,
    );
    let te = &o.terminal;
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
        p.max_heat_rate_w_m2 / 1e3,
        p.max_dynamic_pressure_pa / 1e3,
        p.max_load_factor,
        p.alpha_min_rad.to_degrees(),
        p.alpha_max_rad.to_degrees(),
        p.bank_max_abs_rad.to_degrees()
    );
    let sd = &o.attitude_error_std_deg;
    outln!(
        "attitude error std (AOA, sideslip, bank): {:.4} {:.4} {:.4} deg; C_L/C_D error at 100 s {:.3}/{:.3} %",
        sd[0],
        sd[1],
        sd[2],
        o.cl_error_snapshot_pct,
        o.cd_error_snapshot_pct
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
    if inp.config.replan.enabled() {
        outln!(
            "distance to the target at the end: {:.1} m",
            o.target_miss_m
        );
    }
    outln!("flight wall time {:.2} s", o.wall_s);
    Ok(())
}

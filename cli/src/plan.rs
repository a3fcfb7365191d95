//! `reentry plan`: a mission's reference trajectory by GPM.

use crate::outln;
use crate::output::{Outcome, Stop, create_dir, metadata, read, write_table};
use reentry::trajectory::mission::{Mission, PlanSummary, reference_table};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Mission TOML (see campaigns/paper_offline.toml).
    mission: PathBuf,
    /// Output directory.
    #[arg(long, default_value = "results/plan")]
    out: PathBuf,
}

pub fn run(a: Args) -> Outcome {
    let (name, text) = read(&a.mission)?;
    let m = Mission::from_toml(&name, &text).map_err(|e| e.to_string())?;
    // Not `Mission::reference`: a plan that did not converge is written too, to be looked at.
    let plan = m.plan().map_err(|e| format!("{name}: {e}"))?;
    let (table, summary) = reference_table(&m, &plan);
    create_dir(&a.out)?;
    let meta = metadata(&[
        ("mission", text.clone()),
        ("status", summary.status.clone()),
    ]);
    let path = write_table(&table, &a.out, "reference.parquet", &meta)?;
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    let jpath = a.out.join("plan.json");
    std::fs::write(&jpath, json + "\n")
        .map_err(|e| format!("cannot write {}: {e}", jpath.display()))?;
    report(&summary)?;
    outln!("wrote {} and {}", path.display(), jpath.display());
    if summary.status != "converged" {
        return Err(Stop::Error(format!(
            "{name}: the planner did not converge ({})",
            summary.message
        )));
    }
    Ok(())
}

fn report(s: &PlanSummary) -> Outcome {
    outln!(
        "{}: {} iterations ({} 3-DOF), {:.2} s; final {:.4}° N {:.4}° E, {:.1} m, {:.2} m/s, γ {:.3}° at {:.1} s",
        s.status,
        s.iterations,
        s.iterations_3dof,
        s.solve_wall_s,
        s.final_lat_deg,
        s.final_lon_deg,
        s.final_altitude_m,
        s.final_speed_mps,
        s.final_gamma_deg,
        s.final_time_s
    );
    outln!(
        "max heating {:.1} kW/m², dynamic pressure {:.1} kPa, load factor {:.3}",
        s.max_heat_rate_w_m2 / 1e3,
        s.max_dynamic_pressure_pa / 1e3,
        s.max_load_factor
    );
    Ok(())
}

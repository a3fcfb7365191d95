//! `reentry check`: the CI gate on a campaign's success rate, either the fixed-n Wilson bound
//! (`--min-success`) or the sequential gate over the prefix of run ids (`--gate`).

use crate::gate::{GateArgs, conclude};
use crate::outln;
use crate::output::{Outcome, Stop, confidence_ok};
use reentry_analysis::{Results, check, dataset_faults, gate_report, success_bound};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Results directory.
    dir: PathBuf,
    /// Required lower bound of the success rate, 0…1 (the fixed-n check of every run).
    #[arg(long, required_unless_present = "gate", conflicts_with = "gate")]
    min_success: Option<f64>,
    /// Confidence of the bound.
    #[arg(long, default_value_t = 0.95)]
    confidence: f64,
    #[command(flatten)]
    gate: GateArgs,
}

pub fn run(a: Args) -> Outcome {
    confidence_ok(a.confidence)?;
    let gate = a.gate.gate()?;
    if let Some(min) = a.min_success
        && !(0.0..=1.0).contains(&min)
    {
        return Err(Stop::Error(format!(
            "--min-success must lie in [0, 1], got {min}"
        )));
    }
    let r = Results::load(&a.dir).map_err(|e| e.to_string())?;
    if let Some(g) = gate {
        return sequential(&r, &g);
    }
    let min = a.min_success.unwrap_or(1.0);
    if let Some(why) = check(&r, min, a.confidence).map_err(|e| e.to_string())? {
        return Err(Stop::Error(format!("check failed: {why}")));
    }
    let (k, n, low) = success_bound(&r, a.confidence).map_err(|e| e.to_string())?;
    outln!(
        "check passed: {k}/{n} successes, {:.0} % lower bound {low:.3} ≥ {min}, no errors, all {n} runs present",
        100.0 * a.confidence,
    );
    Ok(())
}

/// The sequential gate over the dataset's prefix of run ids, on a dataset fit for a gate
/// ([`dataset_faults`]: a broken or twice-stored run fails it as in the fixed-n check).
fn sequential(r: &Results, g: &reentry_analysis::gate::Gate) -> Outcome {
    let dir = r.dir.display();
    if let Some(why) = dataset_faults(r, false).map_err(|e| e.to_string())? {
        return Err(Stop::Error(format!("check failed: {why}")));
    }
    let report = gate_report(r, *g).map_err(|e| e.to_string())?;
    let rest = match report.first_missing {
        Some(id) => format!(
            "{dir} holds runs 0…{} of the campaign's {} without a gap and lacks run {id}: fly on with `reentry run CAMPAIGN --out {dir} --resume --gate {}`",
            report.prefix_runs.saturating_sub(1),
            report.campaign_runs,
            g.threshold()
        ),
        None => format!(
            "every one of the campaign's {} runs used",
            report.campaign_runs
        ),
    };
    conclude(g, &report.state, &rest)
}

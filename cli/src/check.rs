//! `reentry check`: the CI gate on a campaign's success rate, either the fixed-n Wilson bound
//! (`--min-success`) or the sequential gate over the prefix of run ids (`--gate`).

use crate::gate::{GateArgs, conclude};
use crate::outln;
use crate::output::{Outcome, Stop, confidence_ok};
use reentry_analysis::{Results, check, gate_report, summarize};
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
    let s = summarize(&r, a.confidence).map_err(|e| e.to_string())?;
    outln!(
        "check passed: {}/{} successes, {:.0} % lower bound {:.3} ≥ {min}, no errors, all {} runs present",
        s.successes,
        s.runs,
        100.0 * a.confidence,
        s.success_interval.0,
        s.runs
    );
    Ok(())
}

/// The sequential gate over the dataset's prefix of run ids; a run with status error or a run
/// stored twice fails the check as in the fixed-n one (a broken run is not a miss).
fn sequential(r: &Results, g: &reentry_analysis::gate::Gate) -> Outcome {
    let dir = r.dir.display();
    if r.expected.is_none() {
        return Err(Stop::Error(format!(
            "check failed: {dir} has no manifest: it is not a campaign's results"
        )));
    }
    let errors = r
        .count_status(reentry_schema::RunStatus::Error)
        .map_err(|e| e.to_string())?;
    if errors > 0 {
        return Err(Stop::Error(format!(
            "check failed: {errors} runs of {dir} ended with status error"
        )));
    }
    let dup = r.duplicate_runs().map_err(|e| e.to_string())?;
    if let Some(first) = dup.first() {
        return Err(Stop::Error(format!(
            "check failed: {dir} holds {} run(s) more than once (first: run {first}): shards of different runs were mixed into one directory",
            dup.len()
        )));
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

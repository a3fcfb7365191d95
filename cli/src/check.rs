//! `reentry check`: the CI gate on a campaign's success rate.

use crate::outln;
use crate::output::{Outcome, Stop, confidence_ok};
use reentry_analysis::{Results, check, summarize};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Results directory.
    dir: PathBuf,
    /// Required lower bound of the success rate, 0…1.
    #[arg(long)]
    min_success: f64,
    /// Confidence of the bound.
    #[arg(long, default_value_t = 0.95)]
    confidence: f64,
}

pub fn run(a: Args) -> Outcome {
    confidence_ok(a.confidence)?;
    let min = a.min_success;
    if !(0.0..=1.0).contains(&min) {
        return Err(Stop::Error(format!(
            "--min-success must lie in [0, 1], got {min}"
        )));
    }
    let r = Results::load(&a.dir).map_err(|e| e.to_string())?;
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

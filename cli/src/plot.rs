//! `reentry plot`: a campaign's figures (PNG and SVG, `reentry-analysis`).

use crate::outln;
use crate::output::{Outcome, confidence_ok};
use reentry_analysis::{Results, plot::campaign_figures, summarize};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Results directory.
    dir: PathBuf,
    /// Output directory for the figures (default DIR/plots).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Confidence of the success-rate intervals.
    #[arg(long, default_value_t = 0.95)]
    confidence: f64,
}

pub fn run(a: Args) -> Outcome {
    confidence_ok(a.confidence)?;
    let r = Results::load(&a.dir).map_err(|e| e.to_string())?;
    let s = summarize(&r, a.confidence).map_err(|e| e.to_string())?;
    let out = a.out.unwrap_or_else(|| a.dir.join("plots"));
    let files = campaign_figures(&r, &s, &out).map_err(|e| e.to_string())?;
    for f in files {
        outln!("wrote {}", f.display());
    }
    Ok(())
}

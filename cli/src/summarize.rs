//! `reentry summarize`: a campaign's results in text or JSON (polars, `reentry-analysis`).

use crate::outln;
use crate::output::{Outcome, confidence_ok, counts_line};
use reentry_analysis::{Percentiles, Results, Summary, summarize};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// Results directory (all part files of all shards).
    dir: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Confidence of the success-rate interval.
    #[arg(long, default_value_t = 0.95)]
    confidence: f64,
}

pub fn run(a: Args) -> Outcome {
    confidence_ok(a.confidence)?;
    let r = Results::load(&a.dir).map_err(|e| e.to_string())?;
    let s = summarize(&r, a.confidence).map_err(|e| e.to_string())?;
    if a.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    header(&s, &a.dir)?;
    percentiles(&s)?;
    let vc: Vec<String> = s
        .violation_counts
        .iter()
        .map(|(k, v)| format!("{k}: {v} runs"))
        .collect();
    outln!("violations: {}", vc.join(", "));
    path_limits(&s)?;
    worst_and_drivers(&s)
}

fn header(s: &Summary, dir: &Path) -> Outcome {
    outln!(
        "{} ({}): {} runs, {} missing; {} successes, rate {:.3}, {:.0} % Wilson interval [{:.3}, {:.3}]",
        s.campaign,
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
    for part in &s.absent_parts {
        outln!("damaged: {part}");
    }
    if let Some(first) = s.duplicate_runs.first() {
        outln!(
            "{} run ids are stored more than once (first: run {first})",
            s.duplicate_runs.len()
        );
    }
    outln!("statuses: {}", counts_line(&s.status_counts));
    Ok(())
}

fn percentiles(s: &Summary) -> Outcome {
    percentile_table("|value|", &s.percentiles, 4)?;
    if let Some(rp) = &s.replans {
        let share = if rp.asked == 0 {
            f64::NAN
        } else {
            100.0 * rp.converged as f64 / rp.asked as f64
        };
        outln!(
            "replans: {} asked, {} converged ({share:.1} %), {} skipped, {} flew a fallback; {}; wall time per replan p50 {:.3} s, p99 {:.3} s, max {:.3} s",
            rp.asked,
            rp.converged,
            rp.skipped,
            rp.fallbacks,
            counts_line(&rp.status_counts),
            rp.wall_s.0,
            rp.wall_s.1,
            rp.wall_s.2
        );
    }
    Ok(())
}

fn path_limits(s: &Summary) -> Outcome {
    outln!(
        "path limits: {} of {} runs inside all three (heating, dynamic pressure, load factor)",
        s.inside_path_limits,
        s.runs
    );
    percentile_table("excess over the limit, %", &s.path_excess, 2)
}

/// A table of percentiles under the heading `head`, values with `digits` decimals.
fn percentile_table(head: &str, rows: &[Percentiles], digits: usize) -> Outcome {
    outln!(
        "{head:<28} {:>6} {:>12} {:>12} {:>12} {:>12}",
        "n",
        "p50",
        "p90",
        "p99",
        "max"
    );
    for p in rows {
        outln!(
            "{:<28} {:>6} {:>12.digits$} {:>12.digits$} {:>12.digits$} {:>12.digits$}",
            p.column,
            p.n,
            p.p50,
            p.p90,
            p.p99,
            p.max
        );
    }
    Ok(())
}

fn worst_and_drivers(s: &Summary) -> Outcome {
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

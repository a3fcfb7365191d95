//! `reentry summarize`: a campaign's results in text or JSON (polars, `reentry-analysis`).

use crate::outln;
use crate::output::{Outcome, confidence_ok, counts_line};
use reentry_analysis::{Percentiles, Results, Summary, SummaryOptions, summarize_with};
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
    /// Coverage of the upper tolerance bounds (the share of flights bounded), 0…1.
    #[arg(long, default_value_t = 0.9973)]
    coverage: f64,
    /// Confidence of the upper tolerance bounds, 0…1.
    #[arg(long, default_value_t = 0.9)]
    tolerance_confidence: f64,
}

pub fn run(a: Args) -> Outcome {
    confidence_ok(a.confidence)?;
    strictly_inside("--coverage", a.coverage)?;
    strictly_inside("--tolerance-confidence", a.tolerance_confidence)?;
    let r = Results::load(&a.dir).map_err(|e| e.to_string())?;
    let opts = SummaryOptions {
        confidence: a.confidence,
        tolerance_coverage: a.coverage,
        tolerance_confidence: a.tolerance_confidence,
    };
    let s = summarize_with(&r, &opts).map_err(|e| e.to_string())?;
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
    tolerance_bounds(&s)?;
    worst_and_drivers(&s)?;
    failure_drivers(&s)?;
    sensitivities(&s)
}

/// A level strictly between 0 and 1, named `flag`.
fn strictly_inside(flag: &str, x: f64) -> Result<(), String> {
    if x.is_finite() && x > 0.0 && x < 1.0 {
        Ok(())
    } else {
        Err(format!("{flag} must lie strictly between 0 and 1, got {x}"))
    }
}

fn tolerance_bounds(s: &Summary) -> Outcome {
    let Some(first) = s.tolerance_bounds.first() else {
        return Ok(());
    };
    outln!(
        "upper tolerance bounds: at least {:.2} % of the flights at or below, with {:.0} % confidence (order statistics, distribution-free):",
        100.0 * first.coverage,
        100.0 * first.confidence
    );
    for t in &s.tolerance_bounds {
        match (t.rank, t.bound) {
            (Some(k), Some(b)) => outln!(
                "  {:<28} {:>12.4}  (value {k} of {} upwards)",
                t.column,
                b,
                t.n
            ),
            _ => outln!(
                "  {:<28} too few runs: {} finite values, the bound needs at least {}",
                t.column,
                t.n,
                t.runs_needed
            ),
        }
    }
    Ok(())
}

fn failure_drivers(s: &Summary) -> Outcome {
    let named: Vec<&str> = s
        .failure_drivers
        .iter()
        .filter(|d| d.significant)
        .map(|d| d.quantity.as_str())
        .collect();
    outln!(
        "failure drivers (failure rate per quantile bin, permutation χ² test, Holm over {} quantities at 5 %): {}",
        s.failure_drivers.len(),
        if named.is_empty() {
            "none significant".to_string()
        } else {
            named.join(", ")
        }
    );
    for d in &s.failure_drivers {
        let bins: Vec<String> = d
            .bins
            .iter()
            .map(|b| {
                format!(
                    "[{:.4}, {:.4}] {}/{} ({:.1}–{:.1} %)",
                    b.low,
                    b.high,
                    b.failures,
                    b.runs,
                    100.0 * b.interval.0,
                    100.0 * b.interval.1
                )
            })
            .collect();
        outln!(
            "  {:<24} p {:.4}, Holm {:.4}{}  {}",
            d.quantity,
            d.p_value,
            d.p_holm,
            if d.significant { " *" } else { "" },
            bins.join("  ")
        );
    }
    Ok(())
}

fn sensitivities(s: &Summary) -> Outcome {
    outln!(
        "first-order sensitivity indices Var(E[Y|X])/Var(Y) (binned, bootstrap 95 %; * significant, permutation test, Holm at 5 %), three largest per output:"
    );
    let mut last = "";
    let mut shown = 0;
    for e in &s.sensitivities {
        if e.output != last {
            last = &e.output;
            shown = 0;
            outln!("  {}:", e.output);
        }
        if shown < 3 {
            outln!(
                "    {:<24} {:>7.3} [{:.3}, {:.3}]{}",
                e.quantity,
                e.index,
                e.interval.0,
                e.interval.1,
                if e.significant { " *" } else { "" }
            );
            shown += 1;
        }
    }
    Ok(())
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

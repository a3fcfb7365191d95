//! `reentry replay`: one stored run flown again, its history written, its row verified.

use crate::output::{Outcome, Stop, create_dir, faults, metadata, write_history, write_table};
use crate::{errln, outln};
use reentry::campaign::replay::{Replay, StoredRun, replay, stored_run};
use reentry::results::Mismatch;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// Results directory.
    dir: PathBuf,
    /// Run id.
    #[arg(long)]
    run: u64,
    /// Output directory (default DIR-replay-run-ID beside DIR: never inside the dataset,
    /// whose readers take every Parquet file under it).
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
}

pub fn run(a: Args) -> Outcome {
    let hz = a.history_hz;
    if !(hz > 0.0 && hz <= MAX_HISTORY_HZ) {
        return Err(Stop::Error(format!(
            "--history-hz must lie within (0, {MAX_HISTORY_HZ}] Hz (at most the largest control rate), got {hz}"
        )));
    }
    let faults = faults(a.inject_faults.as_deref())?;
    // The readers' checks first: a directory mixing campaigns is refused, naming the odd files.
    reentry_analysis::Results::load(&a.dir).map_err(|e| e.to_string())?;
    let stored = stored_run(&a.dir, a.run).map_err(|e| e.to_string())?;
    if stored.written_by != reentry::VERSION {
        errln!(
            "warning: {} was written by reentry {}, this is {}; a mismatch may come from the version",
            stored.part.display(),
            stored.written_by,
            reentry::VERSION
        );
    }
    let out = match a.out {
        Some(o) => o,
        None => beside(&a.dir, a.run)?,
    };
    create_dir(&out)?;
    let r = replay(&stored, hz, &faults).map_err(|e| e.to_string())?;
    for p in write(&stored, &r, &out, a.no_plots)? {
        outln!("wrote {}", p.display());
    }
    verdict(&stored, &r, &a.dir)
}

/// Largest history rate, Hz: the flight's largest control rate.
const MAX_HISTORY_HZ: f64 = 1000.0;

/// The default output of a replay of run `run` of `dir`: `NAME-replay-run-ID` beside it.
fn beside(dir: &Path, run: u64) -> Result<PathBuf, Stop> {
    let full =
        std::fs::canonicalize(dir).map_err(|e| Stop::Error(format!("{}: {e}", dir.display())))?;
    let name = full
        .file_name()
        .map_or_else(|| "results".into(), |n| n.to_string_lossy().to_string());
    Ok(full.with_file_name(format!("{name}-replay-run-{run}")))
}

fn write(
    stored: &StoredRun,
    r: &Replay,
    out: &Path,
    no_plots: bool,
) -> Result<Vec<PathBuf>, String> {
    let meta = metadata(&[
        ("campaign", stored.campaign_text.clone()),
        ("run_id", stored.run_id.to_string()),
    ]);
    let mut written = vec![write_table(&r.table, out, "run.parquet", &meta)?];
    if let Some(o) = r.row.outcome() {
        written.push(write_table(
            &reentry::campaign::tables::replan_table(&o.replans),
            out,
            "replans.parquet",
            &meta,
        )?);
        if let Some(h) = &o.history {
            let title = format!("{} run {}", stored.campaign.name, stored.run_id);
            written.extend(write_history(
                h,
                &stored.campaign.vehicle,
                out,
                &meta,
                (!no_plots).then_some(title.as_str()),
            )?);
        }
    }
    Ok(written)
}

fn verdict(stored: &StoredRun, r: &Replay, dir: &Path) -> Outcome {
    let show = |c: &Option<reentry::results::Value>| {
        c.as_ref()
            .map_or_else(|| "(absent)".to_string(), |c| c.to_string())
    };
    for m in &r.mismatches {
        outln!(
            "  {:<32} stored {:<24} replayed {}",
            m.column,
            show(&m.stored),
            show(&m.replayed)
        );
    }
    let id = stored.run_id;
    if !r.mismatches.is_empty() {
        let cols: Vec<&str> = r
            .mismatches
            .iter()
            .map(|m: &Mismatch| m.column.as_str())
            .collect();
        return Err(Stop::Error(format!(
            "replay of run {id} differs from the stored row of {} in {} column(s): {}",
            dir.display(),
            cols.len(),
            cols.join(", ")
        )));
    }
    outln!(
        "run {id} ({}, {}): all {} stored values reproduced exactly (wall times aside)",
        r.row.status(),
        if r.row.success() {
            "success"
        } else {
            "not a success"
        },
        r.compared
    );
    Ok(())
}

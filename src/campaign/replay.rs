//! Replaying one run of a results directory: its campaign from the text stored in the part
//! file that holds it, its inputs and seed from that campaign, the flight flown again and
//! its row compared with the stored one, value by value.

use super::definition::Campaign;
use super::runner::{Faults, RunRow, fly_run, rows_table};
use crate::results::dataset::{DatasetError, part_with_run};
use crate::results::{Mismatch, ResultsError, Table, Value, compare_rows};
use crate::trajectory::mission::ReferenceError;
use reentry_schema::{meta, run as col};
use std::path::{Path, PathBuf};

/// The wall-time columns: no replay reproduces them.
pub const WALL_TIME_COLUMNS: [&str; 4] = [
    col::RUN_WALL_S.name,
    col::REPLAN_WALL_S.name,
    col::REPLAN_EACH_WALL_S.name,
    col::REPLAN_MAX_WALL_S.name,
];

/// Why a run cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The directory or its files.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// A part file could not be read.
    #[error(transparent)]
    Results(#[from] ResultsError),
    /// No part holds the run.
    #[error("{dir}: no part file holds run {run_id}")]
    NoRun {
        /// The directory.
        dir: String,
        /// The run asked for.
        run_id: u64,
    },
    /// The part's metadata has no campaign text to replay from.
    #[error("{0}: its metadata holds no campaign text")]
    NoCampaign(String),
    /// The stored campaign text does not parse or validate (this version reads it otherwise).
    #[error("{0}")]
    Campaign(String),
    /// The sample rate of the history asked for.
    #[error("the history's sample rate must be a positive number of Hz, got {0}")]
    HistoryRate(f64),
    /// The campaign's offline reference.
    #[error("offline reference: {0}")]
    Reference(#[from] ReferenceError),
}

/// A run as a results directory stores it.
#[derive(Debug, Clone)]
pub struct StoredRun {
    /// The run.
    pub run_id: u64,
    /// The part file holding it.
    pub part: PathBuf,
    /// The campaign, parsed from the part's stored text.
    pub campaign: Campaign,
    /// That text.
    pub campaign_text: String,
    /// Version of `reentry` that wrote the part ("?" if it does not say).
    pub written_by: String,
    /// The stored row, every column by name.
    pub row: Vec<(String, Value)>,
}

/// Run `run_id` of the results directory `dir`, as stored.
pub fn stored_run(dir: &Path, run_id: u64) -> Result<StoredRun, ReplayError> {
    let no_run = || ReplayError::NoRun {
        dir: dir.display().to_string(),
        run_id,
    };
    let (part, metadata) = part_with_run(dir, run_id)?.ok_or_else(no_run)?;
    let get = |k: &str| {
        metadata
            .iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| v.clone())
    };
    let part_name = part.display().to_string();
    let text = get(meta::CAMPAIGN).ok_or_else(|| ReplayError::NoCampaign(part_name.clone()))?;
    let campaign = Campaign::from_toml(&format!("{part_name} (stored campaign)"), &text)
        .map_err(|e| ReplayError::Campaign(e.to_string()))?;
    let table = Table::read_parquet(&part)?;
    let i = table
        .u64_column(col::RUN_ID.name)
        .and_then(|ids| ids.iter().position(|&id| id == run_id))
        .ok_or_else(no_run)?;
    Ok(StoredRun {
        run_id,
        row: table.row(i).ok_or_else(no_run)?,
        part,
        campaign,
        campaign_text: text,
        written_by: get(meta::REENTRY_VERSION).unwrap_or_else(|| "?".into()),
    })
}

/// A replayed run: its row, as a one-row run table, and where it differs from the stored one.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The replayed run (its outcome holds the time history).
    pub row: RunRow,
    /// Its run-table row.
    pub table: Table,
    /// Columns whose replayed value differs from the stored one (wall times aside).
    pub mismatches: Vec<Mismatch>,
    /// Columns compared.
    pub compared: usize,
}

/// Fly `stored` again exactly as its campaign flew it (same inputs, seed and reference),
/// recording its time history at `history_hz`, and compare its row with the stored one.
pub fn replay(stored: &StoredRun, history_hz: f64, faults: &Faults) -> Result<Replay, ReplayError> {
    if !(history_hz.is_finite() && history_hz > 0.0) {
        return Err(ReplayError::HistoryRate(history_hz));
    }
    let campaign = &stored.campaign;
    let plan = campaign.mission.reference()?;
    let row = replay_run(
        campaign,
        &plan.reference,
        &campaign.mission.eta,
        stored.run_id,
        history_hz,
        faults,
    );
    let table = rows_table(campaign, std::slice::from_ref(&row));
    let replayed = table.row(0).unwrap_or_default();
    let mismatches = compare_rows(&stored.row, &replayed, &WALL_TIME_COLUMNS);
    let compared = replayed
        .iter()
        .filter(|(n, _)| !WALL_TIME_COLUMNS.contains(&n.as_str()))
        .count();
    Ok(Replay {
        row,
        table,
        mismatches,
        compared,
    })
}

/// Re-fly run `run_id` of `campaign` exactly as the campaign flew it (same inputs, seed and
/// reference), recording its time history at `history_hz` (recording only reads the state,
/// so the flight is the same). The gain table is computed afresh, so a replay also checks the
/// campaign's shared table.
pub fn replay_run(
    campaign: &Campaign,
    reference: &crate::trajectory::Solution<12, 3>,
    reference_eta: &crate::vehicle::CoeffFactors,
    run_id: u64,
    history_hz: f64,
    faults: &Faults,
) -> RunRow {
    let mut inputs = campaign.inputs(run_id, campaign.strata().as_ref());
    inputs.flight.history_hz = history_hz;
    fly_run(campaign, reference, reference_eta, None, inputs, faults)
}

//! Running a campaign: the offline reference once, the runs in parallel (rayon), each run's
//! failure its own, rows written to the dataset as runs finish.

use super::definition::{Campaign, RunInputs};
pub use super::rows::rows_table;
use super::verdict::judge;
use crate::input::Validate;
use crate::results::dataset::{Dataset, DatasetError, Manifest};
use crate::simulation::{FlightOutcome, FlightStatus, SharedGains, fly_shared};
use crate::trajectory::Solution;
use crate::vehicle::CoeffFactors;
use std::collections::BTreeSet;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use reentry_schema::RunStatus;
pub use reentry_schema::{SCHEMA_VERSION, Shard};

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Worker threads (0: rayon's default).
    pub threads: usize,
    /// Shard.
    pub shard: Shard,
    /// Continue an interrupted campaign in `out`.
    pub resume: bool,
    /// Faults to inject (tests of the failure paths; [`Faults::none`] otherwise).
    pub faults: Faults,
}

/// Where a campaign stands, after each run it flew ([`run_campaign_observed`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Runs flown so far by this invocation.
    pub flown: u64,
    /// Runs this invocation has to fly.
    pub to_fly: u64,
    /// Successes among those flown.
    pub successes: u64,
    /// The run just flown.
    pub run_id: u64,
    /// Whether it succeeded.
    pub success: bool,
}

/// Errors that stop a campaign (a run's own failure never does).
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// The output directory or its files.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// The offline reference could not be planned.
    #[error("offline reference: {0}")]
    Reference(String),
    /// Thread pool.
    #[error("thread pool: {0}")]
    Pool(String),
    /// A run option out of its range.
    #[error("{0}")]
    Options(String),
    /// A run's drawn flight lies outside a flight setting's bound (a dispersion reaching
    /// beyond what a flight may be); found before the first run.
    #[error(
        "run {run}: its dispersions draw a flight outside the bounds: {source} (narrow the dispersion)"
    )]
    Draw {
        /// The run.
        run: u64,
        /// The bound it breaks, with the flight key.
        source: crate::input::Invalid,
    },
    /// Writing a part failed: the campaign stopped there.
    #[error(
        "{source}; stopped after {flown} of the {to_fly} runs to fly (the complete parts stay; --resume continues from them)"
    )]
    Write {
        /// The write error.
        source: DatasetError,
        /// Runs flown before stopping (those of the failed part included).
        flown: u64,
        /// Runs this invocation had to fly.
        to_fly: u64,
    },
}

/// Most worker threads a campaign may be given: far above any node's cores (each thread
/// flies one run at a time and holds its stack), low enough that a typo cannot exhaust the
/// machine.
pub const MAX_THREADS: usize = 1024;

impl RunOptions {
    /// The options' ranges for `campaign`: threads within 0…[`MAX_THREADS`], and a shard
    /// count no larger than the campaign's runs (a larger one leaves shards without a run).
    pub fn validate(&self, campaign: &Campaign) -> Result<(), CampaignError> {
        if self.threads > MAX_THREADS {
            return Err(CampaignError::Options(format!(
                "--threads must lie within 0…{MAX_THREADS} (0: one per core), got {}",
                self.threads
            )));
        }
        let Shard { index, count } = self.shard;
        Shard::new(index, count).map_err(|e| CampaignError::Options(format!("--shard: {e}")))?;
        if count > campaign.runs {
            return Err(CampaignError::Options(format!(
                "--shard {index}/{count}: N exceeds the campaign's {} runs, so some shards would hold no run",
                campaign.runs
            )));
        }
        let f = &self.faults;
        if let Some(id) = f
            .panic_runs
            .iter()
            .chain(&f.nonfinite_runs)
            .find(|&&id| id >= campaign.runs)
        {
            return Err(CampaignError::Options(format!(
                "--inject-faults: run {id} does not exist (the campaign has runs 0…{})",
                campaign.runs - 1
            )));
        }
        Ok(())
    }
}

/// What a campaign did.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignSummary {
    /// Runs in this shard.
    pub runs_in_shard: u64,
    /// Runs already complete before this invocation (resume).
    pub already_done: u64,
    /// Runs flown now.
    pub flown: u64,
    /// Successes among the runs flown now.
    pub successes: u64,
    /// Runs with status `error` among those flown now.
    pub errors: u64,
    /// Wall time, s (reference planning included).
    pub wall_s: f64,
    /// Wall time of the offline reference, s.
    pub reference_wall_s: f64,
}

/// One run's row.
#[derive(Debug, Clone)]
pub struct RunRow {
    pub(super) inputs: RunInputs,
    pub(super) status: RunStatus,
    pub(super) success: bool,
    pub(super) reason: Option<String>,
    pub(super) outcome: Option<FlightOutcome>,
}

impl RunRow {
    /// The flight's outcome (None when the run panicked or its inputs were invalid).
    pub fn outcome(&self) -> Option<&FlightOutcome> {
        self.outcome.as_ref()
    }

    /// How the run ended (docs/results.md).
    pub fn status(&self) -> RunStatus {
        self.status
    }

    /// `ok` and every success criterion of the campaign met.
    pub fn success(&self) -> bool {
        self.success
    }
}

/// Faults to inject, to exercise the failure paths (docs/campaigns.md): an explicit option
/// of the run API (the CLI's hidden `--inject-faults`), never read from the environment.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Faults {
    /// Runs that panic inside the flight (an `error` row).
    pub panic_runs: BTreeSet<u64>,
    /// Runs whose state overflows to non-finite (an absurd drag factor: an `error` row).
    pub nonfinite_runs: BTreeSet<u64>,
    /// Writing part files fails from this part of the invocation on (0: the first), as on a
    /// full disk.
    pub fail_writes_from_part: Option<usize>,
}

impl Faults {
    /// No fault.
    pub fn none() -> Self {
        Self::default()
    }

    /// Parse `"panic:3,nonfinite:5,write:0"` (run 3 panics, run 5 overflows, writing fails
    /// from the first part).
    pub fn parse(spec: &str) -> Result<Self, String> {
        let mut f = Self::default();
        for item in spec.split(',').map(str::trim).filter(|i| !i.is_empty()) {
            let (kind, n) = item
                .split_once(':')
                .ok_or_else(|| format!("--inject-faults: expected KIND:N, got `{item}`"))?;
            let n: u64 = n
                .trim()
                .parse()
                .map_err(|_| format!("--inject-faults: bad number in `{item}`"))?;
            match kind.trim() {
                "panic" => {
                    f.panic_runs.insert(n);
                }
                "nonfinite" => {
                    f.nonfinite_runs.insert(n);
                }
                "write" => {
                    f.fail_writes_from_part =
                        Some(usize::try_from(n).map_err(|_| format!("--inject-faults: `{item}`"))?);
                }
                other => {
                    return Err(format!(
                        "--inject-faults: unknown fault `{other}` (panic, nonfinite, write)"
                    ));
                }
            }
        }
        Ok(f)
    }
}

thread_local! {
    /// Set while this thread flies a run inside [`fly_run`]'s `catch_unwind`.
    static IN_RUN: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Keep the panic hook from printing the panics of runs: [`fly_run`] turns each into its row's
/// `error` with the message, so the hook's raw `thread '…' panicked at` line on stderr only
/// repeats it out of context. Panics anywhere else still reach the hook installed before.
/// A binary calls this once; the library never changes the hook on its own.
pub fn quiet_run_panics() {
    let before = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !IN_RUN.with(std::cell::Cell::get) {
            before(info);
        }
    }));
}

/// Fly one run; never panics (a panic inside becomes the row's `error`). `shared` is the
/// reference's gain table computed once for the campaign (None: the run computes its own).
pub fn fly_run(
    campaign: &Campaign,
    reference: &Solution<12, 3>,
    reference_eta: &CoeffFactors,
    shared: Option<&SharedGains>,
    inputs: RunInputs,
    faults: &Faults,
) -> RunRow {
    let mut flight = inputs.flight.clone();
    if faults.nonfinite_runs.contains(&inputs.run_id) {
        // A valid but absurd drag factor: the state overflows to non-finite within a step.
        flight.truth_eta.d0 = 1e300;
    }
    let panics = faults.panic_runs.contains(&inputs.run_id);
    IN_RUN.with(|r| r.set(true));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        if panics {
            panic!("injected fault (--inject-faults)");
        }
        fly_shared(&flight, reference, reference_eta, shared)
    }));
    IN_RUN.with(|r| r.set(false));
    let (status, success, reason, outcome) = match result {
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "panic".into());
            (RunStatus::Error, false, Some(format!("panic: {msg}")), None)
        }
        Ok(Err(invalid)) => (
            RunStatus::Error,
            false,
            Some(format!("invalid run inputs: {invalid}")),
            None,
        ),
        Ok(Ok(o)) => {
            let (status, reason) = match &o.status {
                FlightStatus::Completed => (RunStatus::Ok, None),
                FlightStatus::LeftEnvelope(r) => {
                    (RunStatus::Failed, Some(format!("left the envelope: {r}")))
                }
                other => (
                    RunStatus::Error,
                    Some(format!("{}: {}", other.as_str(), other.reason())),
                ),
            };
            let verdict = judge(campaign, &o);
            let success = status == RunStatus::Ok && verdict.is_none();
            let reason = reason.or(verdict);
            (status, success, reason, Some(o))
        }
    };
    RunRow {
        inputs,
        status,
        success,
        reason,
        outcome,
    }
}

/// Run `campaign` (whose file text is `text`, recorded and hashed) into `opts.out`.
///
/// Everything is validated before the output directory is touched; on `resume` the runs
/// already in complete part files are skipped and a changed campaign is refused.
pub fn run_campaign(
    campaign: &Campaign,
    text: &str,
    opts: &RunOptions,
) -> Result<CampaignSummary, CampaignError> {
    run_campaign_observed(campaign, text, opts, &mut |_| ControlFlow::Continue(()))
}

/// The Latin hypercube strata of a campaign's quantities ([`Campaign::strata`]).
type Strata = std::collections::BTreeMap<String, Vec<u64>>;

/// Every run of `shard` as drawn: its flight within the flight's bounds, checked before the
/// first run (the dispersions' supports are checked at validation; an unbounded normal can
/// still draw beyond a bound, and a campaign must not fail halfway for it).
fn validate_draws(
    campaign: &Campaign,
    shard: Shard,
    strata: Option<&Strata>,
) -> Result<(), CampaignError> {
    for id in (0..campaign.runs).filter(|id| shard.contains(*id)) {
        let flight = campaign.inputs(id, strata).flight;
        flight.validate().map_err(|e| CampaignError::Draw {
            run: id,
            source: e.within("flight"),
        })?;
    }
    Ok(())
}

/// What every run of a campaign shares.
struct Job<'a> {
    campaign: &'a Campaign,
    reference: &'a Solution<12, 3>,
    eta: &'a CoeffFactors,
    shared: Option<&'a SharedGains>,
    strata: Option<&'a Strata>,
    faults: &'a Faults,
}

/// Fly `todo` on `pool`'s threads, each taking the next id in order (rather than rayon's
/// splitting of the range, which would fly both halves at once and leave no prefix behind a
/// stop), sending each row to `tx`, until the ids run out or `stop` is set.
fn fly_in_id_order(
    pool: &rayon::ThreadPool,
    job: &Job<'_>,
    todo: &[u64],
    tx: mpsc::Sender<RunRow>,
    stop: &AtomicBool,
) {
    let next = AtomicUsize::new(0);
    pool.scope(|s| {
        for _ in 0..pool.current_num_threads() {
            let (tx, next) = (tx.clone(), &next);
            s.spawn(move |_| {
                while !stop.load(Ordering::Relaxed) {
                    let Some(&id) = todo.get(next.fetch_add(1, Ordering::Relaxed)) else {
                        break;
                    };
                    let inputs = job.campaign.inputs(id, job.strata);
                    let row = fly_run(
                        job.campaign,
                        job.reference,
                        job.eta,
                        job.shared,
                        inputs,
                        job.faults,
                    );
                    // The receiver outlives the producers unless writing failed.
                    if tx.send(row).is_err() {
                        stop.store(true, Ordering::Relaxed);
                    }
                }
            });
        }
        drop(tx);
    });
}

/// [`run_campaign`], calling `on_run` on the calling thread after each run is flown (a
/// progress display, a sequential gate; the library draws none itself). When it answers
/// `Break`, no further run starts; the runs in flight end and are written, so the dataset
/// stays complete and resumable.
///
/// Runs start in run-id order (each worker takes the next id), so what has been flown at any
/// moment is, but for the runs in flight, a prefix of the campaign's ids.
pub fn run_campaign_observed(
    campaign: &Campaign,
    text: &str,
    opts: &RunOptions,
    on_run: &mut dyn FnMut(Progress) -> ControlFlow<()>,
) -> Result<CampaignSummary, CampaignError> {
    opts.validate(campaign)?;
    // The strata once: the draws' check and the runs use the same.
    let strata = campaign.strata();
    validate_draws(campaign, opts.shard, strata.as_ref())?;
    let start = std::time::Instant::now();
    let manifest = manifest_of(campaign, text, opts);
    // The directory's checks before the offline solve: a wrong --out costs nothing.
    Dataset::preflight(&opts.out, &manifest, opts.resume)?;
    Dataset::probe_writable(&opts.out, &manifest)?;
    let t_ref = std::time::Instant::now();
    let plan = campaign
        .mission
        .reference()
        .map_err(|e| CampaignError::Reference(e.to_string()))?;
    let reference_wall_s = t_ref.elapsed().as_secs_f64();
    let mut dataset = Dataset::open(&opts.out, &manifest, text, opts.resume)?;
    let done = dataset.completed_run_ids()?;
    let in_shard: Vec<u64> = (0..campaign.runs)
        .filter(|id| opts.shard.contains(*id))
        .collect();
    let todo: Vec<u64> = in_shard
        .iter()
        .copied()
        .filter(|id| !done.contains(id))
        .collect();
    // The gain table of the undispersed flight; runs whose dispersions change the vehicle
    // model or the guidance compute their own. A failure here is each run's to report.
    let shared = SharedGains::new(&campaign.flight, &plan.reference)
        .ok()
        .flatten();
    let job = Job {
        campaign,
        reference: &plan.reference,
        eta: &campaign.mission.eta,
        shared: shared.as_ref(),
        strata: strata.as_ref(),
        faults: &opts.faults,
    };
    let pool = thread_pool(opts.threads)?;
    let mut tally = Tally::default();
    fly_and_write(&pool, job, &todo, &mut dataset, opts, on_run, &mut tally).map_err(|source| {
        CampaignError::Write {
            source,
            flown: tally.flown,
            to_fly: todo.len() as u64,
        }
    })?;
    Ok(CampaignSummary {
        runs_in_shard: in_shard.len() as u64,
        already_done: (in_shard.len() - todo.len()) as u64,
        flown: tally.flown,
        successes: tally.successes,
        errors: tally.errors,
        wall_s: start.elapsed().as_secs_f64(),
        reference_wall_s,
    })
}

/// What a campaign's results directory says of it: the campaign, its text's hash, the
/// versions that write it, its seed, size and shard.
fn manifest_of(campaign: &Campaign, text: &str, opts: &RunOptions) -> Manifest {
    Manifest {
        campaign: campaign.name.clone(),
        campaign_hash: Campaign::text_hash(text),
        schema_version: SCHEMA_VERSION,
        crate_version: crate::VERSION.to_string(),
        master_seed: campaign.seed,
        runs: campaign.runs,
        shard: opts.shard,
    }
}

/// The runs' thread pool: `threads` workers, or rayon's default for 0.
fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, CampaignError> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if threads > 0 {
        b = b.num_threads(threads);
    }
    b.build().map_err(|e| CampaignError::Pool(e.to_string()))
}

/// The runs flown so far, their successes and errors.
#[derive(Default)]
struct Tally {
    flown: u64,
    successes: u64,
    errors: u64,
}

/// Fly `todo` on `pool` and write the rows as they come, a part of `part_runs` rows at a
/// time, telling `on_run` of each run. On the first write error or when the observer asks,
/// the workers start no further run; the runs in flight end, and the complete parts stay
/// (`--resume` continues from them).
fn fly_and_write(
    pool: &rayon::ThreadPool,
    job: Job<'_>,
    todo: &[u64],
    dataset: &mut Dataset,
    opts: &RunOptions,
    on_run: &mut dyn FnMut(Progress) -> ControlFlow<()>,
    tally: &mut Tally,
) -> Result<(), DatasetError> {
    let campaign = job.campaign;
    let part_runs = campaign.output.part_runs;
    let n_todo = todo.len() as u64;
    let (tx, rx) = mpsc::channel::<RunRow>();
    let stop = AtomicBool::new(false);
    let faults = job.faults;
    let mut parts_written = 0usize;
    let mut write = |dataset: &mut Dataset, rows: &[RunRow]| -> Result<(), DatasetError> {
        if faults
            .fail_writes_from_part
            .is_some_and(|k| parts_written >= k)
        {
            return Err(DatasetError::Io {
                path: opts.out.display().to_string(),
                message: "injected write failure (--inject-faults)".into(),
            });
        }
        dataset.write_part(&rows_table(campaign, rows))?;
        parts_written += 1;
        Ok(())
    };
    std::thread::scope(|scope| -> Result<(), DatasetError> {
        let stop = &stop;
        let producer = scope.spawn(move || fly_in_id_order(pool, &job, todo, tx, stop));
        let mut buffer: Vec<RunRow> = Vec::with_capacity(part_runs);
        let mut result = Ok(());
        for row in rx.iter() {
            tally.flown += 1;
            tally.successes += row.success as u64;
            tally.errors += (row.status == RunStatus::Error) as u64;
            let asked = on_run(Progress {
                flown: tally.flown,
                to_fly: n_todo,
                successes: tally.successes,
                run_id: row.inputs.run_id,
                success: row.success,
            });
            if asked.is_break() {
                stop.store(true, Ordering::Relaxed);
            }
            buffer.push(row);
            if buffer.len() >= part_runs {
                result = write(dataset, &buffer);
                buffer.clear();
                if result.is_err() {
                    stop.store(true, Ordering::Relaxed);
                    break;
                }
            }
        }
        // Dropping the receiver makes the runs in flight end their workers' loops.
        drop(rx);
        if !buffer.is_empty() && result.is_ok() {
            result = write(dataset, &buffer);
        }
        let _ = producer.join();
        result
    })
}

/// Default output directory of a campaign: `results/<name>`.
pub fn default_out(campaign: &Campaign) -> PathBuf {
    Path::new("results").join(&campaign.name)
}

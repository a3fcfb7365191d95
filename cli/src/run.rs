//! `reentry run`: a campaign into a results directory, with a progress bar on a terminal and
//! plain progress lines in a log, optionally stopped early by the sequential gate.

use crate::gate::{GateArgs, conclude};
use crate::output::{Outcome, Stop, faults, read};
use crate::{errln, outln};
use reentry::campaign::{Campaign, Progress, RunOptions, Shard, run_campaign_observed};
use reentry_analysis::gate::{Decision, Gate, SequentialGate};
use std::io::IsTerminal as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct Args {
    /// Campaign TOML (see campaigns/ and docs/campaigns.md).
    campaign: PathBuf,
    /// Output directory (default results/<campaign name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Run only shard K of N: the runs with id ≡ K (mod N).
    #[arg(long)]
    shard: Option<String>,
    /// Continue an interrupted campaign in OUT (refused if the campaign file changed).
    #[arg(long)]
    resume: bool,
    /// Test route to the failure paths: `panic:ID,nonfinite:ID,write:PART` (docs/campaigns.md).
    #[arg(long, hide = true)]
    inject_faults: Option<String>,
    #[command(flatten)]
    gate: GateArgs,
}

/// Plain progress lines for a log (stderr not a terminal): at each tenth of the runs and at
/// most every [`LogLines::EVERY`] otherwise.
struct LogLines {
    start: Instant,
    last: Instant,
    next_tenth: u64,
    /// When the first run ended: the ETA's rate counts from there, not from the offline
    /// reference's solve before it.
    first: Option<Instant>,
}

impl LogLines {
    const EVERY: Duration = Duration::from_secs(30);

    fn new() -> Self {
        let now = Instant::now();
        Self {
            start: now,
            last: now,
            next_tenth: 1,
            first: None,
        }
    }

    /// The line after `p`, if one is due.
    fn line(&mut self, p: &Progress) -> Option<String> {
        let tenth = (10 * p.flown).checked_div(p.to_fly).unwrap_or(10);
        let now = Instant::now();
        let first = *self.first.get_or_insert(now);
        if tenth < self.next_tenth && now.duration_since(self.last) < Self::EVERY {
            return None;
        }
        self.next_tenth = self.next_tenth.max(tenth + 1);
        self.last = now;
        let elapsed = now.duration_since(self.start).as_secs_f64();
        let per_run = if p.flown >= 2 {
            now.duration_since(first).as_secs_f64() / (p.flown - 1) as f64
        } else {
            elapsed
        };
        let eta = per_run * (p.to_fly - p.flown.min(p.to_fly)) as f64;
        Some(format!(
            "progress: {}/{} runs ({:.0} %), {} successes ({:.1} %), {} elapsed, ETA {}",
            p.flown,
            p.to_fly,
            100.0 * p.flown as f64 / p.to_fly.max(1) as f64,
            p.successes,
            100.0 * p.successes as f64 / p.flown.max(1) as f64,
            clock(elapsed),
            clock(eta)
        ))
    }
}

/// "1 h 02 min", "12 min 05 s", "42 s".
fn clock(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match (s / 3600, s / 60 % 60, s % 60) {
        (0, 0, sec) => format!("{sec} s"),
        (0, min, sec) => format!("{min} min {sec:02} s"),
        (h, min, _) => format!("{h} h {min:02} min"),
    }
}

/// The gate fed with the runs already in `out` (a resumed campaign): every stored outcome, in
/// id order.
fn gate_with_stored(gate: SequentialGate, out: &Path) -> Result<SequentialGate, String> {
    let mut gate = gate;
    let r = reentry_analysis::Results::load(out).map_err(|e| {
        format!(
            "--gate: cannot read the runs already in {}: {e}",
            out.display()
        )
    })?;
    let (ids, ok) = (
        r.run_ids().map_err(|e| e.to_string())?,
        r.bools(reentry_schema::run::SUCCESS.name)
            .map_err(|e| e.to_string())?,
    );
    for (id, ok) in ids.into_iter().zip(ok) {
        gate.push(id, ok);
    }
    Ok(gate)
}

/// What watches the runs as they end: the progress bar (hidden off a terminal, indicatif's own
/// rule), the log lines (off a terminal) and the sequential gate.
struct Observer {
    bar: indicatif::ProgressBar,
    log: Option<LogLines>,
    gate: Option<SequentialGate>,
}

impl Observer {
    fn new(gate: Option<SequentialGate>) -> Self {
        let bar = indicatif::ProgressBar::new(0);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs, {msg}, {per_sec}, ETA {eta}",
        ) {
            bar.set_style(style);
        }
        Self {
            bar,
            log: (!std::io::stderr().is_terminal()).then(LogLines::new),
            gate,
        }
    }

    /// After each run: show it, and stop the campaign once the gate has decided.
    fn on_run(&mut self, p: Progress) -> ControlFlow<()> {
        self.bar.set_length(p.to_fly);
        self.bar.set_position(p.flown);
        self.bar.set_message(format!("{} successes", p.successes));
        if let Some(line) = self.log.as_mut().and_then(|l| l.line(&p)) {
            errln!("{line}");
        }
        let decided = self
            .gate
            .as_mut()
            .is_some_and(|g| g.push(p.run_id, p.success).decision != Decision::Undecided);
        if decided {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

/// `gate`, fed with the runs already in `out` on a resume; refused with a shard.
fn prepare_gate(
    gate: Option<Gate>,
    shard: Shard,
    resume: bool,
    out: &Path,
) -> Result<Option<SequentialGate>, Stop> {
    let Some(g) = gate else {
        return Ok(None);
    };
    if shard != Shard::ALL {
        return Err(Stop::Error(format!(
            "--gate with --shard {shard}: the gate decides on runs 0, 1, 2, … in order, which one shard does not hold; run the shards, then `reentry check DIR --gate P`"
        )));
    }
    let fresh = SequentialGate::new(g);
    Ok(Some(if resume {
        gate_with_stored(fresh, out)?
    } else {
        fresh
    }))
}

/// The campaign's summary lines.
fn report(
    c: &Campaign,
    shard: Shard,
    s: &reentry::campaign::CampaignSummary,
    out: &Path,
) -> Outcome {
    let rate = if s.flown > 0 {
        100.0 * s.successes as f64 / s.flown as f64
    } else {
        f64::NAN
    };
    outln!(
        "{}: {} runs in shard {shard}, {} already done, {} flown: {} successes ({rate:.1} %), {} errors",
        c.name,
        s.runs_in_shard,
        s.already_done,
        s.flown,
        s.successes,
        s.errors
    );
    let fly_s = (s.wall_s - s.reference_wall_s).max(1e-9);
    outln!(
        "wall {:.1} s (offline reference {:.1} s), {:.2} runs/s",
        s.wall_s,
        s.reference_wall_s,
        s.flown as f64 / fly_s
    );
    outln!("results in {}", out.display());
    Ok(())
}

pub fn run(a: Args) -> Outcome {
    let (name, text) = read(&a.campaign)?;
    let c = Campaign::from_toml(&name, &text).map_err(|e| e.to_string())?;
    let shard = match a.shard.as_deref() {
        Some(s) => s.parse::<Shard>().map_err(|e| format!("--shard: {e}"))?,
        None => Shard::ALL,
    };
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| reentry::campaign::runner::default_out(&c));
    let gate = a.gate.gate()?;
    let sequential = prepare_gate(gate, shard, a.resume, &out)?;
    if let (Some(g), Some(sg)) = (&gate, &sequential)
        && sg.state().decision != Decision::Undecided
    {
        outln!(
            "{}: the runs already in {} decide the gate",
            c.name,
            out.display()
        );
        return conclude(g, &sg.state(), "");
    }
    let opts = RunOptions {
        out: out.clone(),
        threads: a.threads,
        shard,
        resume: a.resume,
        faults: faults(a.inject_faults.as_deref())?,
    };
    let mut observer = Observer::new(sequential);
    let result = run_campaign_observed(&c, &text, &opts, &mut |p| observer.on_run(p));
    observer.bar.finish_and_clear();
    report(
        &c,
        shard,
        &result.map_err(|e| format!("{name}: {e}"))?,
        &out,
    )?;
    match (&gate, &observer.gate) {
        (Some(g), Some(sg)) => conclude(
            g,
            &sg.state(),
            &format!("every one of the campaign's {} runs flown", c.runs),
        ),
        _ => Ok(()),
    }
}

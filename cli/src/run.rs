//! `reentry run`: a campaign into a results directory, with a progress bar.

use crate::outln;
use crate::output::{Outcome, faults, read};
use reentry::campaign::{Campaign, Progress, RunOptions, Shard, run_campaign_observed};
use std::path::PathBuf;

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
        .unwrap_or_else(|| reentry::campaign::runner::default_out(&c));
    let opts = RunOptions {
        out: out.clone(),
        threads: a.threads,
        shard,
        resume: a.resume,
        faults: faults(a.inject_faults.as_deref())?,
    };
    // The bar stays hidden when stderr is not a terminal (indicatif's own rule).
    let bar = indicatif::ProgressBar::new(0);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} runs, {msg}, {per_sec}, ETA {eta}",
    ) {
        bar.set_style(style);
    }
    let mut on_run = |p: Progress| {
        bar.set_length(p.to_fly);
        bar.set_position(p.flown);
        bar.set_message(format!("{} successes", p.successes));
    };
    let result = run_campaign_observed(&c, &text, &opts, &mut on_run);
    bar.finish_and_clear();
    let s = result.map_err(|e| format!("{name}: {e}"))?;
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

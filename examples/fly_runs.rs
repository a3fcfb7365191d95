//! Flies chosen runs of a campaign exactly as `reentry run` does, and prints one line per run:
//! its status, whether it succeeds, its replans and its path-limit excess. For measuring a
//! change on a campaign's failures (and on a block of its successes) before a full campaign:
//!
//! ```sh
//! cargo run --release --example fly_runs -- campaigns/dispersion.toml 174,310,358
//! cargo run --release --example fly_runs -- campaigns/dispersion.toml 0..200
//! ```
//!
//! Nothing is written to disk; the last line sums up the successes, the runs inside all
//! three limits, the replans that converged and the replan wall time.

use rayon::prelude::*;
use reentry::campaign::Campaign;
use reentry::campaign::runner::{Faults, fly_run};
use reentry::simulation::ReplanStatus;

/// What one flown run adds to the summary line.
#[derive(Default)]
struct Flown {
    id: u64,
    success: bool,
    /// Inside all three path limits.
    inside: bool,
    replans: usize,
    converged: usize,
    replan_wall_s: f64,
    /// Each replan's status and wall time, s.
    replan_times: Vec<(ReplanStatus, f64)>,
}

/// The run ids of `spec`: `A..B` or a comma-separated list, each below `runs`.
fn run_ids(spec: &str, runs: u64) -> Result<Vec<u64>, Box<dyn std::error::Error>> {
    let ids: Vec<u64> = if let Some((a, b)) = spec.split_once("..") {
        (a.trim().parse()?..b.trim().parse()?).collect()
    } else {
        spec.split(',')
            .map(|x| x.trim().parse::<u64>())
            .collect::<Result<_, _>>()?
    };
    match ids.iter().find(|&&id| id >= runs) {
        Some(bad) => Err(format!("run id {bad} is not below the campaign's {runs} runs").into()),
        None => Ok(ids),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [campaign_path, spec] = args.as_slice() else {
        return Err("usage: fly_runs CAMPAIGN.toml A..B|ID,ID,...".into());
    };
    let text = std::fs::read_to_string(campaign_path)?;
    let campaign = Campaign::from_toml(campaign_path, &text)?;
    let ids = run_ids(spec, campaign.runs)?;
    let plan = campaign.mission.plan()?;
    let strata = campaign.strata();
    let start = std::time::Instant::now();
    let lines: Vec<Flown> = ids
        .par_iter()
        .map(|&id| {
            let mut inputs = campaign.inputs(id, strata.as_ref());
            inputs.flight.history_hz = 0.0;
            let row = fly_run(
                &campaign,
                &plan.reference,
                &campaign.mission.eta,
                None,
                inputs,
                &Faults::none(),
            );
            let Some(o) = row.outcome() else {
                println!("run {id:4} {}", row.status());
                return Flown {
                    id,
                    ..Flown::default()
                };
            };
            let lim = &campaign.vehicle.limits;
            let excess = o.path.excess_pct(lim);
            let inside = excess.iter().all(|&e| e <= 0.0);
            let converged = o
                .replans
                .iter()
                .filter(|r| r.status == ReplanStatus::Converged)
                .count();
            let times: Vec<String> = o
                .replans
                .iter()
                .map(|r| format!("{:.0}{}", r.start_s, &r.status.as_str()[..1]))
                .collect();
            println!(
                "run {id:4} {:>10} success {} end {:6.0} s miss {:7.0} m Δh {:6.0} m Δv {:6.1} m/s excess q̇ {:6.2} q {:6.2} n {:6.2} % \
                 replans {} ({} s) [{}]",
                row.status().to_string(),
                row.success(),
                o.final_time_s,
                o.target_miss_m,
                o.terminal.altitude_m,
                o.terminal.speed_mps,
                excess[0],
                excess[1],
                excess[2],
                o.replans.len(),
                format_args!("{:.1}", o.replan_wall_s()),
                times.join(" ")
            );
            Flown {
                id,
                success: row.success(),
                inside,
                replans: o.replans.len(),
                converged,
                replan_wall_s: o.replan_wall_s(),
                replan_times: o.replans.iter().map(|r| (r.status, r.wall_s)).collect(),
            }
        })
        .collect();
    let n = lines.len();
    let ok = lines.iter().filter(|l| l.success).count();
    let inside = lines.iter().filter(|l| l.inside).count();
    let replans: usize = lines.iter().map(|l| l.replans).sum();
    let converged: usize = lines.iter().map(|l| l.converged).sum();
    let wall: f64 = lines.iter().map(|l| l.replan_wall_s).sum();
    let failed: Vec<String> = lines
        .iter()
        .filter(|l| !l.success)
        .map(|l| l.id.to_string())
        .collect();
    print_replan_times(
        lines
            .iter()
            .flat_map(|l| l.replan_times.iter().copied())
            .collect(),
    );
    println!(
        "{ok} of {n} succeed, {inside} inside all limits; {converged} of {replans} replans \
         converged, {wall:.0} s of replan wall time; {:.0} s in all; failed: {}",
        start.elapsed().as_secs_f64(),
        failed.join(",")
    );
    Ok(())
}

/// Per-replan wall time, s, by how the replan ended: count, median, p99, max and sum.
fn print_replan_times(mut all: Vec<(ReplanStatus, f64)>) {
    let line = |what: &str, w: &mut Vec<f64>| {
        if w.is_empty() {
            return;
        }
        w.sort_by(f64::total_cmp);
        let at = |p: f64| w[((w.len() - 1) as f64 * p).round() as usize];
        println!(
            "replans {what:>18}: {:5}  median {:6.3}  p99 {:6.3}  max {:6.3}  sum {:8.1} s",
            w.len(),
            at(0.5),
            at(0.99),
            w[w.len() - 1],
            w.iter().sum::<f64>()
        );
    };
    for s in ReplanStatus::ALL {
        let mut w: Vec<f64> = all.iter().filter(|r| r.0 == *s).map(|r| r.1).collect();
        line(s.as_str(), &mut w);
    }
    let mut w: Vec<f64> = all.drain(..).map(|r| r.1).collect();
    line("all", &mut w);
}

//! Captures the online replan problems of real campaign runs as JSON lines (one problem a
//! line), for the planner regression set `tests/data/replan_problems.jsonl`:
//!
//! ```sh
//! cargo run --release --example capture_replans -- campaigns/dispersion.toml OUT.jsonl 0/25
//! ```
//!
//! flies the runs of shard 0/25 exactly as the campaign does (recording a replan's problem
//! does not change the flight) and writes each of their replans with its run id, its index in
//! the run and how the flight's planner ended on it. Instead of a shard, the third argument
//! may list run ids (`ids=75,91,274`).

use rayon::prelude::*;
use reentry::campaign::runner::{Faults, fly_run};
use reentry::campaign::{Campaign, Shard};
use serde_json::json;
use std::io::Write;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [campaign_path, out_path, shard] = args.as_slice() else {
        return Err("usage: capture_replans CAMPAIGN.toml OUT.jsonl K/N|ids=A,B,...".into());
    };
    let text = std::fs::read_to_string(campaign_path)?;
    let campaign = Campaign::from_toml(campaign_path, &text)?;
    let ids: Vec<u64> = if let Some(list) = shard.strip_prefix("ids=") {
        let ids = list
            .split(',')
            .map(|x| x.trim().parse::<u64>())
            .collect::<Result<Vec<_>, _>>()?;
        if let Some(bad) = ids.iter().find(|&&id| id >= campaign.runs) {
            return Err(format!(
                "run id {bad} is not below the campaign's {} runs",
                campaign.runs
            )
            .into());
        }
        ids
    } else {
        let shard: Shard = shard.parse()?;
        (0..campaign.runs)
            .filter(|&id| shard.contains(id))
            .collect()
    };
    let plan = campaign.mission.plan()?;
    let strata = campaign.strata();
    let lines: Vec<Vec<String>> = ids
        .par_iter()
        .map(|&id| {
            let mut inputs = campaign.inputs(id, strata.as_ref());
            inputs.flight.record_replan_problems = true;
            inputs.flight.history_hz = 0.0;
            let row = fly_run(
                &campaign,
                &plan.reference,
                &campaign.mission.eta,
                None,
                inputs,
                &Faults::none(),
            );
            let mut out = Vec::new();
            if let Some(o) = row.outcome() {
                for (k, r) in o.replans.iter().enumerate() {
                    if let Some(p) = &r.problem {
                        let line = json!({
                            "run_id": id,
                            "replan": k,
                            "flight_status": r.status,
                            "flight_wall_s": r.wall_s,
                            "problem": p,
                        });
                        out.push(line.to_string());
                    }
                }
            }
            eprintln!("run {id}: {} replans, {}", out.len(), row.status());
            out
        })
        .collect();
    let mut f = std::io::BufWriter::new(std::fs::File::create(out_path)?);
    for l in lines.iter().flatten() {
        writeln!(f, "{l}")?;
    }
    Ok(())
}

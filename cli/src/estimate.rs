//! `reentry estimate`: the UKF coefficient estimator on its own (the paper's section 4.3).

use crate::outln;
use crate::output::{Outcome, Stop, create_dir, metadata, write_table};
use reentry::estimation::experiment::{Experiment, history_table, summarize};
use reentry::input::Validate;
use reentry::vehicle::CoeffFactors;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Seed of the measurement noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Flight duration, s.
    #[arg(long, default_value_t = 150.0)]
    duration_s: f64,
    /// Position measurement noise (1σ per axis), m.
    #[arg(long, default_value_t = 10.0)]
    position_sigma_m: f64,
    /// Speed measurement noise (1σ), m/s.
    #[arg(long, default_value_t = 0.1)]
    speed_sigma_mps: f64,
    /// Output directory.
    #[arg(long, default_value = "results/estimate")]
    out: PathBuf,
}

/// The paper's reading of the estimate: settled after 70 s, errors quoted at 70 s and 100 s.
const SETTLED_S: f64 = 70.0;
const QUOTED_AT_S: [f64; 2] = [70.0, 100.0];

pub fn run(a: Args) -> Outcome {
    let mut exp = Experiment::paper_case(a.seed);
    exp.duration_s = a.duration_s;
    exp.estimator.position_sigma_m = a.position_sigma_m;
    exp.estimator.speed_sigma_mps = a.speed_sigma_mps;
    if !(a.duration_s.is_finite() && a.duration_s >= 1.0) {
        return Err(Stop::Error(format!(
            "--duration-s must be at least 1 s, got {}",
            a.duration_s
        )));
    }
    exp.estimator
        .validate()
        .map_err(|e| format!("estimator setting {e}"))?;
    let rec = exp.run();
    create_dir(&a.out)?;
    let meta = metadata(&[
        ("seed", a.seed.to_string()),
        (
            "case",
            "paper coefficient error: eta_D = 1.1, eta_L0 = 0.8".into(),
        ),
    ]);
    let path = write_table(&history_table(&rec), &a.out, "estimate.parquet", &meta)?;
    let s = summarize(&rec, SETTLED_S, &QUOTED_AT_S);
    for (t, cl, cd) in &s.at {
        outln!("t = {t:5.1} s: C_L error {cl:.3} %, C_D error {cd:.3} %");
    }
    outln!(
        "worst after {:.0} s: C_L {:.3} %, C_D {:.3} %",
        s.settled_s,
        s.worst_cl_pct,
        s.worst_cd_pct
    );
    if let Some(r) = rec.last() {
        let truth = exp.truth_eta.to_array();
        for (i, name) in CoeffFactors::NAMES.iter().enumerate() {
            outln!(
                "{name:7} {:.4} ± {:.4} (truth {:.2})",
                r.eta[i],
                r.eta_std[i],
                truth[i]
            );
        }
    }
    outln!("wrote {} ({} rows)", path.display(), rec.len());
    Ok(())
}

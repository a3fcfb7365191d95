//! The `reentry` command line: one module per subcommand, each mapping its arguments to a
//! library call and printing what came of it. Errors are one sentence on stderr and a
//! non-zero exit; a closed standard output ends a command quietly.

mod output;

mod gate;

mod check;
mod estimate;
mod fly;
mod plan;
mod plot;
mod replay;
mod run;
mod simulate;
mod summarize;

use clap::{Parser, Subcommand};
use output::Stop;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "reentry",
    version,
    about = "Monte Carlo campaigns of closed-loop re-entry IGC"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fly the 3-DOF point-mass model open loop at constant AOA and bank from the paper's
    /// initial state (60 km, 0°/0°, 6400 m/s, γ = 0°, heading 90°) down to a final altitude.
    Simulate(simulate::Args),
    /// Generate a mission's reference trajectory by the Gauss pseudospectral method (3-DOF
    /// optimum, then the 12-state problem with moments as controls); writes
    /// OUT/reference.parquet and OUT/plan.json.
    Plan(plan::Args),
    /// Run a dispersion campaign: every run a full closed-loop flight, in parallel, one row per
    /// run in a Parquet dataset (OUT/part-*.parquet and a manifest; docs/results.md); with
    /// --gate, stopped as soon as the sequential success-rate gate decides.
    Run(run::Args),
    /// Summarize a campaign's results with polars: success rate with its Wilson interval,
    /// statuses, percentiles of terminal errors and replan time, violations, the ten worst runs
    /// and the dispersed quantities that drive misses and failures (docs/analysis.md).
    Summarize(summarize::Args),
    /// The CI gate: fail (one sentence, non-zero exit) when the lower confidence bound of the
    /// success rate is below P, when any run has status error, or when the dataset is empty or
    /// incomplete for its campaign; with --gate, the sequential gate on the prefix of run ids
    /// (PASS exit 0, FAIL 1, UNDECIDED 3).
    Check(check::Args),
    /// Draw a campaign's figures with plotters, each as PNG and SVG: terminal footprint with
    /// its 1σ/3σ ellipses, histograms and empirical CDFs of the terminal errors, replan wall
    /// time, success rate against the most influential dispersed quantity (docs/analysis.md).
    Plot(plot::Args),
    /// Re-fly one run of a campaign from the campaign text stored in the dataset and the run's
    /// recorded inputs and seed; writes its full time history and figures and checks that its
    /// row equals the stored one (wall times aside); exits non-zero on a mismatch.
    Replay(replay::Args),
    /// Fly one closed-loop flight (truth 6-DOF, UKF, LQR guidance, sliding-mode attitude
    /// control, online replanning) along the mission's offline reference; writes
    /// OUT/summary.parquet, OUT/history.parquet, OUT/replans.parquet, OUT/reference.parquet
    /// and the figures OUT/errors.png and OUT/attitude.png.
    Fly(fly::Args),
    /// Run the UKF coefficient estimator on its own: the paper's coefficient-error case
    /// (C_D +10 %, C_L0 −20 %) flown open loop along a glide α/σ schedule with noisy
    /// navigation measurements; writes the estimate history to OUT/estimate.parquet.
    Estimate(estimate::Args),
}

fn main() -> ExitCode {
    // A run's panic is its row's `error`, with the message; the hook need not print it too.
    reentry::campaign::runner::quiet_run_panics();
    let result = match Cli::parse().command {
        Command::Simulate(a) => simulate::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Run(a) => run::run(a),
        Command::Summarize(a) => summarize::run(a),
        Command::Check(a) => check::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Fly(a) => fly::run(a),
        Command::Estimate(a) => estimate::run(a),
    };
    match result {
        Ok(()) | Err(Stop::Closed) => ExitCode::SUCCESS,
        Err(Stop::Error(msg)) => {
            errln!("error: {msg}");
            ExitCode::FAILURE
        }
        Err(Stop::Undecided(msg)) => {
            errln!("{msg}");
            ExitCode::from(output::UNDECIDED_EXIT)
        }
    }
}

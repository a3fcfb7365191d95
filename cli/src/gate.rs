//! `--gate P --alpha A`, shared by `reentry run` and `reentry check`: the sequential
//! success-rate gate (`reentry_analysis::gate`, docs/analysis.md) and how its verdict ends the
//! command: PASS exits 0, FAIL 1, UNDECIDED [`crate::output::UNDECIDED_EXIT`].

use crate::outln;
use crate::output::{Outcome, Stop};
use reentry_analysis::gate::{Decision, Gate, GateState};

#[derive(clap::Args, Clone, Copy)]
pub struct GateArgs {
    /// Sequential gate: PASS as soon as the success probability is ≥ P with error ≤ α, FAIL
    /// as soon as it is < P, deciding on runs 0, 1, 2, … in id order (0 < P < 1).
    #[arg(long, value_name = "P")]
    pub gate: Option<f64>,
    /// Error level α of the sequential gate, 0 < α ≤ 0.5.
    #[arg(long, default_value_t = 0.05, requires = "gate")]
    pub alpha: f64,
    /// Wald's SPRT of P + δ against P instead of the mixture: PASS with error ≤ α for p ≤ P,
    /// FAIL with error ≤ α for p ≥ P + δ (0 < δ < 1 − P).
    #[arg(long, value_name = "DELTA", requires = "gate")]
    pub indifference: Option<f64>,
}

impl GateArgs {
    /// The gate asked for, range-checked.
    pub fn gate(&self) -> Result<Option<Gate>, Stop> {
        let Some(p) = self.gate else {
            return Ok(None);
        };
        let bad = |e: reentry_analysis::gate::GateError| Stop::Error(format!("--gate: {e}"));
        let g = Gate::new(p, self.alpha).map_err(bad)?;
        Ok(Some(match self.indifference {
            Some(d) => g.with_indifference(d).map_err(bad)?,
            None => g,
        }))
    }
}

/// One sentence on the state of `g` after its prefix.
fn sentence(g: &Gate, s: &GateState) -> String {
    format!(
        "gate {}: {} successes in runs 0…{} ({} runs); PASS evidence {:.4}, FAIL evidence {:.4}, each against {} (P {}, α {}, {})",
        s.decision.word(),
        s.successes,
        s.runs.saturating_sub(1),
        s.runs,
        s.ln_pass_evidence.exp(),
        s.ln_fail_evidence.exp(),
        1.0 / g.alpha(),
        g.threshold(),
        g.alpha(),
        match g.indifference() {
            Some(d) => format!("SPRT of P + {d} against P"),
            None => "uniform mixture over the rates above and below P".to_string(),
        }
    )
}

/// End the command as the gate's state says; `rest` says why an undecided gate stopped
/// (the campaign's end, or the first missing run).
pub fn conclude(g: &Gate, s: &GateState, rest: &str) -> Outcome {
    match s.decision {
        Decision::Pass => {
            outln!("{}", sentence(g, s));
            Ok(())
        }
        Decision::Fail => Err(Stop::Error(sentence(g, s))),
        Decision::Undecided => Err(Stop::Undecided(format!("{}; {rest}", sentence(g, s)))),
    }
}

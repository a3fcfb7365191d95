//! The guidance gains of the reference being flown: frozen CARE gains (eq. 26 at knots) or
//! the finite-horizon table, and the table a campaign computes once for all its runs.

use super::config::{FlightConfig, GainMode, GuidanceSettings};
use crate::guidance::lqr::GainTable;
use crate::guidance::{GainSchedule, RiccatiError};
use crate::trajectory::Solution;
use crate::vehicle::{CoeffFactors, Vehicle};

/// The gains of the active reference.
pub(super) enum Gains {
    Frozen(GainSchedule),
    FiniteHorizon(GainTable),
}

impl Gains {
    pub(super) fn gain(
        &mut self,
        t: f64,
        v: &Vehicle,
        eta: &CoeffFactors,
        reference: &Solution<12, 3>,
    ) -> Result<nalgebra::SMatrix<f64, 3, 12>, RiccatiError> {
        match self {
            Gains::Frozen(s) => s.gain(t, v, eta, reference),
            Gains::FiniteHorizon(g) => Ok(g.gain(t)),
        }
    }

    pub(super) fn counts(&self) -> (usize, usize) {
        match self {
            Gains::Frozen(s) => (s.solved, s.shifted),
            Gains::FiniteHorizon(_) => (0, 0),
        }
    }
}

/// The finite-horizon gain table of an offline reference (eq. 26 integrated backward with the
/// nominal factors), computed once and shared by every run of a campaign that flies that
/// reference with the same vehicle model and guidance settings: it depends on nothing else,
/// and it is about a tenth of a flight's cost. Frozen-gain guidance has nothing to share (its
/// schedule fills lazily with each run's estimates).
#[derive(Debug, Clone)]
pub struct SharedGains {
    pub(super) table: GainTable,
    vehicle: Vehicle,
    guidance: GuidanceSettings,
    reference: [u64; 4],
}

/// The guidance gains of `reference` for flights of `cfg`, linearized with the factors `eta`.
pub(super) fn gains_for(
    cfg: &FlightConfig,
    reference: &Solution<12, 3>,
    eta: &CoeffFactors,
) -> Result<Gains, RiccatiError> {
    let g = cfg.guidance;
    Ok(match g.gain_mode {
        GainMode::Frozen => {
            Gains::Frozen(GainSchedule::new(reference, &g.weights, g.knot_spacing_s))
        }
        GainMode::FiniteHorizon => Gains::FiniteHorizon(GainTable::finite_horizon(
            &cfg.vehicle,
            eta,
            reference,
            &g.weights,
            &g.terminal_weights,
            g.knot_spacing_s,
        )?),
    })
}

/// A cheap identity of a reference: final time, node count and final state bits (a guard
/// against sharing a table across references, not a proof).
fn fingerprint(r: &Solution<12, 3>) -> [u64; 4] {
    let xf = r.final_state();
    [
        r.tf_s.to_bits(),
        r.node_times_s.len() as u64,
        xf[0].to_bits(),
        xf[2].to_bits(),
    ]
}

impl SharedGains {
    /// The table for flights of `config` along `reference`; None for frozen-gain guidance.
    pub fn new(
        config: &FlightConfig,
        reference: &Solution<12, 3>,
    ) -> Result<Option<Self>, RiccatiError> {
        Ok(
            match gains_for(config, reference, &CoeffFactors::NOMINAL)? {
                Gains::FiniteHorizon(table) => Some(Self {
                    table,
                    vehicle: config.vehicle,
                    guidance: config.guidance,
                    reference: fingerprint(reference),
                }),
                Gains::Frozen(_) => None,
            },
        )
    }

    /// Whether this table is the one a flight of `config` along `reference` would compute.
    pub(super) fn fits(&self, config: &FlightConfig, reference: &Solution<12, 3>) -> bool {
        self.vehicle == config.vehicle
            && self.guidance == config.guidance
            && self.reference == fingerprint(reference)
    }
}

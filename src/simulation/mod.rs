//! The closed-loop simulation (paper Figure 1 and section 4): one flight of the truth vehicle
//! under LQR guidance, sliding-mode attitude control, the UKF and online replanning, with its
//! outcome and time history.

pub mod config;
pub mod flight;
mod gains;
mod limits;
pub mod outcome;
pub mod replanning;
pub mod validation;

/// Tolerance of the loop's tick comparisons, s: times computed from step counts land within
/// rounding of the scheduled ones (1200 steps of 0.1 s is 120 s only to ~1e-13), and a tick
/// due at a time must fire at it.
pub(crate) const TICK_S: f64 = 1e-9;

pub use config::{
    ActuatorFailure, AttitudeSensor, Envelope, EventReplan, FlightConfig, GainMode,
    GuidanceSettings, InitialOffset, LoopRates, PaperScenario, ReplanSettings, ScheduledReplan,
    Target,
};
pub use flight::{fly, fly_shared};
pub use gains::SharedGains;
pub use outcome::{
    FlightOutcome, FlightStatus, History, ReplanPath, ReplanRecord, ReplanStatus, TerminalErrors,
};
pub use validation::FLIGHT_BOUNDS;

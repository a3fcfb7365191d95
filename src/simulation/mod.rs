//! The closed-loop simulation (paper Figure 1 and section 4): one flight of the truth vehicle
//! under LQR guidance, sliding-mode attitude control, the UKF and online replanning, with its
//! outcome and time history.

pub mod config;
pub mod flight;
pub mod outcome;

pub use config::{
    ActuatorFailure, AttitudeSensor, EventReplan, FlightConfig, GainMode, GuidanceSettings,
    InitialOffset, LoopRates, PaperScenario, ReplanSettings, ScheduledReplan, Target,
};
pub use flight::{SharedGains, fly, fly_shared};
pub use outcome::{
    FlightOutcome, FlightStatus, History, ReplanPath, ReplanRecord, ReplanStatus, TerminalErrors,
};

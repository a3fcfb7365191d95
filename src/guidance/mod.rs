//! Trajectory-tracking guidance (paper section 3.3, eqs. 19–26): the LQR on the 12-state 6-DOF
//! model with the moments as inputs, its Riccati solver, and the command model that turns the
//! guidance's moment into the flow-angle commands of the attitude controller, and the path
//! guard that holds those commands inside the heating, dynamic-pressure and load-factor limits.

pub mod command;
pub mod lqr;
pub mod path_guard;
pub mod riccati;

pub use command::{AttitudeCommand, CommandModel};
pub use lqr::{GainKind, GainSchedule, LqrWeights, lqr_gain, state_error, wrap_pi, yield_to_guard};
pub use path_guard::{GuardBounds, PathGuard, PathGuardSettings, guard_bounds};
pub use riccati::{RiccatiError, solve_care};

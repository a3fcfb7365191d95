//! Attitude control (paper section 3.3, eqs. 27–33): the two-layer sliding-mode controller
//! from flow-angle commands to moment commands, and the allocation of those moments to
//! control-surface deflections.

pub mod smc;

pub use smc::{SlidingModeController, SmcGains, deflection_commands};

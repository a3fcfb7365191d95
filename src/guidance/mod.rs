//! Trajectory-tracking guidance (paper section 3.3, eqs. 19–26). So far: the algebraic
//! Riccati solver of eq. 26.

pub mod riccati;

pub use riccati::{RiccatiError, solve_care};

//! Online estimation of the aerodynamic coefficient factors (paper section 3.2, eqs. 11–18):
//! a general unscented Kalman filter ([`ukf`]) and the coefficient estimator built on it
//! ([`coefficients`]).

pub mod coefficients;
pub mod experiment;
pub mod ukf;

pub use coefficients::{CoefficientEstimator, EstimatorSettings};
pub use ukf::{SigmaParams, Ukf, UkfError};

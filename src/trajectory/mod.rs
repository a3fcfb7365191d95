//! Trajectory generation by the Gauss pseudospectral method (paper section 3.1): a general
//! optimal-control layer ([`problem`]), the hp Legendre–Gauss transcription and its sequential
//! convex solver ([`gpm`]) on Clarabel or on the planner's own interior-point method
//! ([`ipm`]), the re-entry problems of eqs. 7–10 ([`glide`]), the point-mass first stage
//! ([`point_mass_stage`]), the two-stage [`planner`], the offline [`mission`] and the online
//! [`replan`].

pub mod glide;
pub mod gpm;
pub mod ipm;
pub mod legendre;
pub mod mesh;
pub mod mission;
pub mod planner;
pub mod point_mass_stage;
pub mod problem;
pub mod replan;
pub mod sparse;

pub use gpm::{Gpm, GpmError, IterationLog, ScpEvent, ScpSettings, Solution, Status};
pub use mesh::Mesh;
pub use problem::{Boundary, Bounds, FinalTime, InitialGuess, OptimalControlProblem, ProblemSpec};

//! Trajectory generation by the Gauss pseudospectral method (paper section 3.1): a general
//! optimal-control layer ([`problem`]), the hp Legendre–Gauss transcription and its sequential
//! convex solver on Clarabel ([`gpm`]), and the re-entry problems of eqs. 7–10.

pub mod gpm;
pub mod legendre;
pub mod mesh;
pub mod mission;
pub mod problem;
pub mod reentry;
pub mod replan;
pub mod sparse;

pub use gpm::{Gpm, GpmError, IterationLog, ScpEvent, ScpSettings, Solution, Status};
pub use mesh::Mesh;
pub use problem::{Boundary, Bounds, FinalTime, InitialGuess, OptimalControlProblem, ProblemSpec};

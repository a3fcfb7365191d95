//! The truth model of the flight: rotating-Earth point-mass equations (docs/dynamics.md, the
//! standard form of the paper's eq. 1), the attitude equations (eq. 2), the 12-state 6-DOF
//! model with moments as inputs (the right-hand side F of eqs. 21–22) with exact Jacobians, the
//! second-order actuators, and a fixed-step RK4 integrator with event location.

pub mod actuator;
pub mod attitude;
pub mod integrate;
pub mod linearization;
pub mod open_loop;
pub mod point_mass;
pub mod six_dof;
pub mod state;

pub use actuator::SecondOrderActuator;
pub use integrate::{EventCrossing, Propagation, propagate, rk4_step};
pub use linearization::six_dof_linearization;
pub use point_mass::point_mass_rhs;
pub use six_dof::{SixDofTerms, six_dof_jacobian, six_dof_rhs};
pub use state::EntryState;

/// Indices of the 12-state vector X_GPM of eq. 9: (r, θ, φ, V, γ, ψ, α, β, σ, ω_x, ω_y, ω_z).
pub mod idx {
    /// Radius from the Earth's centre, m.
    pub const R: usize = 0;
    /// Longitude θ, rad.
    pub const THETA: usize = 1;
    /// Latitude φ, rad.
    pub const PHI: usize = 2;
    /// Earth-relative speed V, m/s.
    pub const V: usize = 3;
    /// Flight-path angle γ, rad.
    pub const GAMMA: usize = 4;
    /// Heading ψ, clockwise from north, rad.
    pub const PSI: usize = 5;
    /// Angle of attack α, rad.
    pub const ALPHA: usize = 6;
    /// Sideslip β, rad.
    pub const BETA: usize = 7;
    /// Bank σ, rad.
    pub const SIGMA: usize = 8;
    /// Roll rate ω_x, rad/s.
    pub const WX: usize = 9;
    /// Pitch rate ω_y, rad/s.
    pub const WY: usize = 10;
    /// Yaw rate ω_z, rad/s.
    pub const WZ: usize = 11;

    /// The point-mass part (r, θ, φ, V, γ, ψ) of a 12-state vector: its first six states.
    #[inline]
    pub fn point_mass<T: Copy>(x: &[T; 12]) -> [T; 6] {
        std::array::from_fn(|i| x[R + i])
    }

    /// The attitude part (α, β, σ, ω_x, ω_y, ω_z) of a 12-state vector: its last six states.
    #[inline]
    pub fn attitude<T: Copy>(x: &[T; 12]) -> [T; 6] {
        std::array::from_fn(|i| x[ALPHA + i])
    }

    /// The 12-state vector of a point-mass state `pm` and an attitude `att`.
    #[inline]
    pub fn join<T: Copy>(pm: &[T; 6], att: &[T; 6]) -> [T; 12] {
        std::array::from_fn(|i| if i < ALPHA { pm[i - R] } else { att[i - ALPHA] })
    }
}

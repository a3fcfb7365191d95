//! Open-loop flight of the point-mass model at constant AOA and bank: the first look at a
//! vehicle, and an initial guess for trajectory optimization.

use super::idx;
use super::integrate::propagate;
use super::point_mass::point_mass_rhs;
use super::state::EntryState;
use crate::vehicle::{CoeffFactors, Vehicle};
use nalgebra::SVector;

/// What an open-loop flight reached.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenLoopFlight {
    /// True when the final altitude was reached (otherwise `max_time_s` ran out first).
    pub reached_final_altitude: bool,
    /// Flight time, s.
    pub time_s: f64,
    /// Final state.
    pub final_state: EntryState,
    /// Maximum heating rate, W/m².
    pub max_heat_rate_w_m2: f64,
    /// Maximum dynamic pressure, Pa.
    pub max_dynamic_pressure_pa: f64,
    /// Maximum load factor (g0 units).
    pub max_load_factor: f64,
    /// Sampled history (t, r, θ, φ, V, γ, ψ) at every step.
    pub history: Vec<(f64, [f64; 6])>,
}

/// Settings of an open-loop flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenLoopSettings {
    /// Constant angle of attack, rad.
    pub alpha_rad: f64,
    /// Constant bank, rad.
    pub sigma_rad: f64,
    /// RK4 step, s.
    pub dt_s: f64,
    /// The flight ends when the altitude falls through this, m.
    pub final_altitude_m: f64,
    /// ... or when this much time has passed, s.
    pub max_time_s: f64,
}

/// Fly the 3-DOF model from `initial` with constant AOA and bank until the altitude falls
/// through the final altitude or the time runs out.
pub fn fly_constant_attitude(
    vehicle: &Vehicle,
    initial: &EntryState,
    eta: &CoeffFactors,
    settings: &OpenLoopSettings,
) -> OpenLoopFlight {
    let OpenLoopSettings {
        alpha_rad,
        sigma_rad,
        dt_s,
        final_altitude_m,
        max_time_s,
    } = *settings;
    let x0 = SVector::<f64, 6>::from(initial.to_point_mass(vehicle));
    let r_end = vehicle.earth.radius_m + final_altitude_m;
    let mut maxima = [0.0f64; 3];
    let mut history = Vec::new();
    let prop = propagate(
        |_t, x: &SVector<f64, 6>| {
            SVector::from(point_mass_rhs(
                vehicle,
                &(*x).into(),
                alpha_rad,
                sigma_rad,
                eta,
            ))
        },
        0.0,
        x0,
        dt_s,
        max_time_s,
        |_t, x| x[idx::R] - r_end,
        1e-4,
        |t, x| {
            let p = vehicle.path_quantities(x[idx::R], x[idx::V], alpha_rad, eta);
            maxima[0] = maxima[0].max(p.heat_rate_w_m2);
            maxima[1] = maxima[1].max(p.dynamic_pressure_pa);
            maxima[2] = maxima[2].max(p.load_factor);
            history.push((t, (*x).into()));
        },
    );
    OpenLoopFlight {
        reached_final_altitude: prop.event.is_some(),
        time_s: prop.t,
        final_state: EntryState::from_point_mass(vehicle, &prop.x.into()),
        max_heat_rate_w_m2: maxima[0],
        max_dynamic_pressure_pa: maxima[1],
        max_load_factor: maxima[2],
        history,
    }
}

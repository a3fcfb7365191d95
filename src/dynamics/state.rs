//! Entry states as users write them (altitude, degrees) and as the models use them.

use super::idx;
use crate::vehicle::Vehicle;
use serde::{Deserialize, Serialize};

/// A point-mass state in user units. The default is the paper's initial state (section 4.2):
/// 60 km, (0°, 0°), 6400 m/s, γ = 0°, heading 90° (east).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EntryState {
    /// Altitude above the spherical Earth, m.
    pub altitude_m: f64,
    /// Longitude θ, deg.
    pub longitude_deg: f64,
    /// Latitude φ, deg.
    pub latitude_deg: f64,
    /// Earth-relative speed, m/s.
    pub speed_mps: f64,
    /// Flight-path angle γ, deg.
    pub flight_path_deg: f64,
    /// Heading ψ, clockwise from north, deg.
    pub heading_deg: f64,
}

impl Default for EntryState {
    fn default() -> Self {
        Self {
            altitude_m: 60_000.0,
            longitude_deg: 0.0,
            latitude_deg: 0.0,
            speed_mps: 6400.0,
            flight_path_deg: 0.0,
            heading_deg: 90.0,
        }
    }
}

impl EntryState {
    /// (r, θ, φ, V, γ, ψ) in SI and radians.
    pub fn to_point_mass(&self, vehicle: &Vehicle) -> [f64; 6] {
        [
            vehicle.earth.radius_m + self.altitude_m,
            self.longitude_deg.to_radians(),
            self.latitude_deg.to_radians(),
            self.speed_mps,
            self.flight_path_deg.to_radians(),
            self.heading_deg.to_radians(),
        ]
    }

    /// Back from (r, θ, φ, V, γ, ψ).
    pub fn from_point_mass(vehicle: &Vehicle, x: &[f64; 6]) -> Self {
        Self {
            altitude_m: x[idx::R] - vehicle.earth.radius_m,
            longitude_deg: x[idx::THETA].to_degrees(),
            latitude_deg: x[idx::PHI].to_degrees(),
            speed_mps: x[idx::V],
            flight_path_deg: x[idx::GAMMA].to_degrees(),
            heading_deg: x[idx::PSI].to_degrees(),
        }
    }
}

/// Central angle between two points given by (longitude, latitude), rad (haversine).
pub fn central_angle(lon1: f64, lat1: f64, lon2: f64, lat2: f64) -> f64 {
    let s_lat = ((lat2 - lat1) * 0.5).sin();
    let s_lon = ((lon2 - lon1) * 0.5).sin();
    let a = s_lat * s_lat + lat1.cos() * lat2.cos() * s_lon * s_lon;
    2.0 * a.sqrt().min(1.0).asin()
}

/// Initial bearing (azimuth, clockwise from north) of the great circle from point 1 to point 2,
/// given by (longitude, latitude), rad.
pub fn bearing(lon1: f64, lat1: f64, lon2: f64, lat2: f64) -> f64 {
    let d_lon = lon2 - lon1;
    (d_lon.sin() * lat2.cos())
        .atan2(lat1.cos() * lat2.sin() - lat1.sin() * lat2.cos() * d_lon.cos())
}

//! The sensors between the truth and the estimator (the paper's Figure 1): the navigation fix
//! (position and speed) that the UKF updates with (eq. 16's measurement), and the flow angles
//! and body rates that the inertial unit reports to the filter and the attitude controller.
//! Each draws its noise from the random stream its caller owns, so a flight's noise is fixed
//! by its seed and independent of how often the other sensor is read.

use crate::dynamics::idx;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// The navigation measurement of eq. 16, a fix of radius r (m), longitude θ and latitude φ
/// (rad) and speed V (m/s).
pub type Measurement = [f64; 4];

/// A simulated navigation fix of the point-mass state `x` (r, θ, φ, V, …): independent
/// Gaussian errors of `position_sigma_m` on each position axis (radius, east, north) and
/// `speed_sigma_mps` on the speed.
pub fn navigation_measurement<R: rand::Rng + ?Sized>(
    x: &[f64],
    position_sigma_m: f64,
    speed_sigma_mps: f64,
    rng: &mut R,
) -> Measurement {
    let n: [f64; 4] = std::array::from_fn(|_| StandardNormal.sample(rng));
    [
        x[idx::R] + position_sigma_m * n[0],
        x[idx::THETA] + position_sigma_m * n[1] / (x[idx::R] * x[idx::PHI].cos()),
        x[idx::PHI] + position_sigma_m * n[2] / x[idx::R],
        x[idx::V] + speed_sigma_mps * n[3],
    ]
}

/// Noise of the attitude the inertial unit reports (flow angles and body rates), 1σ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeSensor {
    /// Flow angles (α, β, σ), deg.
    pub angle_sigma_deg: f64,
    /// Body rates, deg/s.
    pub rate_sigma_deg_s: f64,
}

impl Default for AttitudeSensor {
    fn default() -> Self {
        Self {
            angle_sigma_deg: 0.005,
            rate_sigma_deg_s: 0.002,
        }
    }
}

impl AttitudeSensor {
    /// The flow angles α, β, σ (rad) and body rates p, q, r (rad/s) of the 6-DOF state `x`
    /// ([`idx`] layout), each with its independent Gaussian error.
    pub fn measure<R: rand::Rng + ?Sized>(&self, x: &[f64], rng: &mut R) -> [f64; 6] {
        let (sa, sw) = (
            self.angle_sigma_deg.to_radians(),
            self.rate_sigma_deg_s.to_radians(),
        );
        std::array::from_fn(|i| {
            let n: f64 = StandardNormal.sample(rng);
            x[idx::ALPHA + i] + n * if i < 3 { sa } else { sw }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The sample spread of many fixes is the configured one: 1 m of radius, 1 m east and
    /// north (an angle of 1/r, and 1/(r cos φ) in longitude), 0.1 m/s of speed.
    #[test]
    fn a_fix_has_the_configured_spread_on_each_axis() {
        let x = [6_431_000.0, 0.3, 0.6, 6000.0];
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 20_000;
        let mut sq = [0.0; 4];
        for _ in 0..n {
            let z = navigation_measurement(&x, 1.0, 0.1, &mut rng);
            let e = [
                z[0] - x[0],
                (z[1] - x[1]) * x[0] * x[2].cos(),
                (z[2] - x[2]) * x[0],
                z[3] - x[3],
            ];
            for k in 0..4 {
                sq[k] += e[k] * e[k];
            }
        }
        let sd: Vec<f64> = sq.iter().map(|s| (s / n as f64).sqrt()).collect();
        // The standard error of a sample σ of 20 000 draws is σ/√40 000 = 0.5 %.
        for (k, want) in [1.0, 1.0, 1.0, 0.1].iter().enumerate() {
            assert!((sd[k] / want - 1.0).abs() < 0.02, "axis {k}: {}", sd[k]);
        }
    }

    /// The attitude's errors: the flow angles' σ on the first three, the rates' on the last.
    #[test]
    fn the_attitude_errors_have_the_angle_and_rate_sigmas() {
        let s = AttitudeSensor {
            angle_sigma_deg: 0.05,
            rate_sigma_deg_s: 0.01,
        };
        let mut x = [0.0; 12];
        for (i, v) in x.iter_mut().enumerate() {
            *v = 0.01 * i as f64;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let n = 20_000;
        let mut sq = [0.0; 6];
        for _ in 0..n {
            let m = s.measure(&x, &mut rng);
            for i in 0..6 {
                sq[i] += (m[i] - x[idx::ALPHA + i]).powi(2);
            }
        }
        for (i, s) in sq.iter().enumerate() {
            let want = if i < 3 { 0.05f64 } else { 0.01 }.to_radians();
            let sd = (s / n as f64).sqrt();
            assert!(
                (sd / want - 1.0).abs() < 0.02,
                "channel {i}: {sd} against {want}"
            );
        }
    }
}

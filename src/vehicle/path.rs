//! The path constraints of eqs. 5 and 6: heating rate, dynamic pressure and load factor, their
//! excess over the vehicle's limits, the altitudes at which each limit is reached (the
//! velocity–altitude corridor), and the quasi-equilibrium glide condition.

use super::{AeroTerms, CoeffFactors, Limits, Vehicle};
use crate::scalar::Real;

/// Path-constraint quantities of eq. 5 at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathQuantities<T> {
    /// Heating rate Q = K_Q·√ρ·V^3.15, W/m².
    pub heat_rate_w_m2: T,
    /// Dynamic pressure q = ½ρV², Pa.
    pub dynamic_pressure_pa: T,
    /// Load factor n = √(L²+D²)/(m·g0).
    pub load_factor: T,
}

impl PathQuantities<f64> {
    /// The excess over each limit (heating, dynamic pressure, load factor), % of the limit;
    /// negative: the margin left.
    pub fn excess_pct(&self, lim: &Limits) -> [f64; 3] {
        let pct = |value: f64, limit: f64| 100.0 * (value / limit - 1.0);
        [
            pct(self.heat_rate_w_m2, lim.heat_rate_max_w_m2),
            pct(self.dynamic_pressure_pa, lim.dynamic_pressure_max_pa),
            pct(self.load_factor, lim.load_factor_max),
        ]
    }
}

/// Heating-rate constant K_Q of Q = K_Q·√ρ·V^3.15 (SI, Q in W/m²).
pub const HEATING_K_Q: f64 = 9.4369e-5;

impl Vehicle {
    /// Path quantities of eq. 5 (load factor in units of g0 = μ/R0²).
    pub fn path_quantities<T: Real>(
        &self,
        r_m: T,
        v_mps: T,
        alpha_rad: T,
        eta: &CoeffFactors,
    ) -> PathQuantities<T> {
        // One density for all three (it was evaluated twice, once more inside lift_drag).
        let aero = AeroTerms::new(self, r_m, v_mps);
        let (l, d) = aero.lift_drag(self, alpha_rad, eta);
        PathQuantities {
            heat_rate_w_m2: aero.rho_kg_m3.sqrt() * v_mps.powf(3.15) * HEATING_K_Q,
            dynamic_pressure_pa: aero.dynamic_pressure_pa(),
            load_factor: (l * l + d * d).sqrt() * (1.0 / (self.mass_kg * self.earth.g0())),
        }
    }

    /// The altitudes at which the heating-rate and the dynamic-pressure limits are reached at
    /// speed `v_mps` (eq. 5 with the exponential atmosphere), m: the floors of the
    /// velocity–altitude corridor (the load factor's also depends on α).
    pub fn limit_floors_m(&self, v_mps: f64) -> [f64; 2] {
        let l = &self.limits;
        let rho_heat = (l.heat_rate_max_w_m2 / (HEATING_K_Q * v_mps.powf(3.15))).powi(2);
        let rho_pressure = 2.0 * l.dynamic_pressure_max_pa / (v_mps * v_mps);
        let a = &self.atmosphere;
        [rho_heat, rho_pressure].map(|rho| a.scale_height_m * (a.rho0_kg_m3 / rho).ln())
    }

    /// Quasi-equilibrium glide quantity of eq. 6, g − V²/r − L/m (m/s²); the glide is
    /// sustainable where it is ≤ 0. The paper's text prints V/r; V²/r is the centrifugal term.
    pub fn qeg_margin<T: Real>(&self, r_m: T, v_mps: T, alpha_rad: T, eta: &CoeffFactors) -> T {
        let (l, _) = self.lift_drag(r_m, v_mps, alpha_rad, eta);
        self.earth.gravity(r_m) - v_mps * v_mps / r_m - l * (1.0 / self.mass_kg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_quantities_by_hand() {
        let v = Vehicle::default();
        let r = v.earth.radius_m + 40_000.0;
        let rho = 1.2258 * (-40_000.0f64 / 7254.24).exp();
        let p = v.path_quantities(r, 5000.0, 0.2, &CoeffFactors::NOMINAL);
        assert!((p.dynamic_pressure_pa - 0.5 * rho * 25e6).abs() < 1e-9 * p.dynamic_pressure_pa);
        let q_heat = 9.4369e-5 * rho.sqrt() * 5000f64.powf(3.15);
        assert!((p.heat_rate_w_m2 - q_heat).abs() < 1e-9 * q_heat);
        let (l, d) = v.lift_drag(r, 5000.0, 0.2, &CoeffFactors::NOMINAL);
        let n = (l * l + d * d).sqrt() / (907.2 * 3.986032e14 / 6_378_137f64.powi(2));
        assert!((p.load_factor - n).abs() < 1e-12);
    }

    #[test]
    fn qeg_sign_at_entry() {
        // At 60 km and 6400 m/s with α = 15°, lift cannot hold the glide (the vehicle sinks).
        let v = Vehicle::default();
        let r = v.earth.radius_m + 60_000.0;
        assert!(v.qeg_margin(r, 6400.0, 15f64.to_radians(), &CoeffFactors::NOMINAL) > 0.0);
        // At 35 km the same state is well inside the glide.
        let r = v.earth.radius_m + 35_000.0;
        assert!(v.qeg_margin(r, 6400.0, 15f64.to_radians(), &CoeffFactors::NOMINAL) < 0.0);
    }

    #[test]
    fn the_corridor_floors_are_where_the_limits_are_reached() {
        let v = Vehicle::default();
        for speed in [800.0, 3000.0, 6400.0] {
            let [h_heat, h_pressure] = v.limit_floors_m(speed);
            let r = |h: f64| v.earth.radius_m + h;
            let at_heat = v.path_quantities(r(h_heat), speed, 0.2, &CoeffFactors::NOMINAL);
            let at_pressure = v.path_quantities(r(h_pressure), speed, 0.2, &CoeffFactors::NOMINAL);
            let rel = |a: f64, b: f64| (a / b - 1.0).abs();
            assert!(rel(at_heat.heat_rate_w_m2, v.limits.heat_rate_max_w_m2) < 1e-12);
            assert!(
                rel(
                    at_pressure.dynamic_pressure_pa,
                    v.limits.dynamic_pressure_max_pa
                ) < 1e-12
            );
        }
        // By hand at 6400 m/s: ρ = (2e6 / (9.4369e-5 · 6400^3.15))² = 4.67e-4 kg/m³, so
        // h = 7254.24 · ln(1.2258 / 4.67e-4) = 57.1 km, 2.9 km below the entry altitude.
        let [h_heat, _] = v.limit_floors_m(6400.0);
        assert!((h_heat - 57_100.0).abs() < 200.0, "{h_heat}");
    }
}

//! Second-order actuator with deflection and rate limits (paper section 3.3: natural frequency
//! 10π rad/s, damping 0.707).
//!
//! δ̈ = ω_n²(δ_c − δ) − 2ζω_n δ̇, with the command clipped to the deflection limit, the rate
//! held inside its limit (the acceleration is cut when it would push the rate further out) and
//! the deflection held at its stop. The state is (δ, δ̇) in rad and rad/s.

use crate::vehicle::ActuatorParams;

/// One actuator channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecondOrderActuator {
    /// Natural frequency ω_n, rad/s.
    pub natural_frequency_rad_s: f64,
    /// Damping ratio ζ.
    pub damping: f64,
    /// Deflection limit, rad.
    pub deflection_max_rad: f64,
    /// Rate limit, rad/s.
    pub rate_max_rad_s: f64,
}

impl SecondOrderActuator {
    /// The actuator of the vehicle's parameters.
    pub fn from_params(p: &ActuatorParams) -> Self {
        Self {
            natural_frequency_rad_s: p.natural_frequency_rad_s,
            damping: p.damping,
            deflection_max_rad: p.deflection_max_deg.to_radians(),
            rate_max_rad_s: p.deflection_rate_max_deg_s.to_radians(),
        }
    }

    /// Derivative of (δ, δ̇) for command `cmd_rad`, with the limits applied.
    #[inline]
    pub fn derivative(&self, state: [f64; 2], cmd_rad: f64) -> [f64; 2] {
        let [d, rate] = state;
        let wn = self.natural_frequency_rad_s;
        let cmd = cmd_rad.clamp(-self.deflection_max_rad, self.deflection_max_rad);
        let rate = rate.clamp(-self.rate_max_rad_s, self.rate_max_rad_s);
        let mut acc = wn * wn * (cmd - d) - 2.0 * self.damping * wn * rate;
        if (rate >= self.rate_max_rad_s && acc > 0.0) || (rate <= -self.rate_max_rad_s && acc < 0.0)
        {
            acc = 0.0;
        }
        let mut d_dot = rate;
        if (d >= self.deflection_max_rad && d_dot > 0.0)
            || (d <= -self.deflection_max_rad && d_dot < 0.0)
        {
            d_dot = 0.0;
        }
        [d_dot, acc]
    }

    /// Put a state that an integration step carried past a limit back on it.
    #[inline]
    pub fn clamp_state(&self, state: [f64; 2]) -> [f64; 2] {
        let [mut d, mut rate] = state;
        rate = rate.clamp(-self.rate_max_rad_s, self.rate_max_rad_s);
        if d >= self.deflection_max_rad {
            d = self.deflection_max_rad;
            rate = rate.min(0.0);
        } else if d <= -self.deflection_max_rad {
            d = -self.deflection_max_rad;
            rate = rate.max(0.0);
        }
        [d, rate]
    }

    /// Advance (δ, δ̇) by `dt_s` with the command held (one RK4 step, then the limits).
    pub fn step(&self, state: [f64; 2], cmd_rad: f64, dt_s: f64) -> [f64; 2] {
        let f = |s: [f64; 2]| self.derivative(s, cmd_rad);
        let add = |s: [f64; 2], k: [f64; 2], h: f64| [s[0] + h * k[0], s[1] + h * k[1]];
        let k1 = f(state);
        let k2 = f(add(state, k1, 0.5 * dt_s));
        let k3 = f(add(state, k2, 0.5 * dt_s));
        let k4 = f(add(state, k3, dt_s));
        let next = [
            state[0] + dt_s / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            state[1] + dt_s / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        ];
        self.clamp_state(next)
    }
}

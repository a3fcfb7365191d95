//! The limits a flight commands within and checks: the vehicle's flow-angle box less the
//! guidance's margin, the guidance moment's bound, the command model's leash, and the path
//! guard's bounds on top of them.

use super::config::FlightConfig;
use crate::guidance::GuardBounds;

/// The limits a flight checks and commands within, rad and N·m.
pub(super) struct CommandLimits {
    /// The vehicle's AOA limits, rad.
    pub(super) alpha_lo: f64,
    pub(super) alpha_hi: f64,
    /// Its sideslip and bank magnitude limits, rad.
    pub(super) beta_max: f64,
    pub(super) bank_max: f64,
    /// The guidance moment's bound on each axis.
    pub(super) moment_cap: [f64; 3],
    /// How far the command model may lead the measured attitude.
    pub(super) leash: f64,
    /// The command model's angle bounds (the vehicle's limits less the guidance margin).
    pub(super) cmd_lo: [f64; 3],
    pub(super) cmd_hi: [f64; 3],
    /// The smallest angular accelerations at which the command may stop at those bounds
    /// (α, β, σ), rad/s²: the guidance moment's bound over the pitch, yaw and roll inertias,
    /// what the command model itself can decelerate with.
    pub(super) brake_rad_s2: [f64; 3],
    /// The pitch, yaw and roll inertias, kg·m².
    inertia_kg_m2: [f64; 3],
}

/// Share of the surfaces' moment authority the command's braking may count on: the attitude
/// loop keeps the other half for the disturbances it rejects.
const BRAKE_AUTHORITY_SHARE: f64 = 0.5;

impl CommandLimits {
    /// The limits of the flight `cfg`.
    pub(super) fn of(cfg: &FlightConfig) -> Self {
        let v = cfg.vehicle;
        let lim = v.limits;
        let (alpha_lo, alpha_hi) = (
            lim.alpha_min_deg.to_radians(),
            lim.alpha_max_deg.to_radians(),
        );
        let beta_max = lim.beta_max_deg.to_radians();
        let bank_max = lim.bank_max_deg.to_radians();
        let cm = cfg.guidance.limit_margin_deg.to_radians();
        let moment_cap = v
            .planning_moment_max_n_m()
            .map(|m| m * cfg.guidance.moment_margin);
        let inertia = v.inertia_kg_m2();
        Self {
            alpha_lo,
            alpha_hi,
            beta_max,
            bank_max,
            moment_cap,
            leash: cfg.guidance.leash_deg.to_radians(),
            cmd_lo: [alpha_lo + cm, -beta_max + cm, -bank_max + cm],
            cmd_hi: [alpha_hi - cm, beta_max - cm, bank_max - cm],
            brake_rad_s2: [
                moment_cap[1] / inertia[1],
                moment_cap[2] / inertia[2],
                moment_cap[0] / inertia[0],
            ],
            inertia_kg_m2: [inertia[1], inertia[2], inertia[0]],
        }
    }
}

impl CommandLimits {
    /// The angular accelerations (α, β, σ) at which the command may stop at its bounds at
    /// the dynamic pressure `q_pa`, rad/s²: half of what the surfaces' full deflection gives
    /// the attitude loop there, never less than [`CommandLimits::brake_rad_s2`]. The authority grows
    /// with q, and with it how fast a command may run up to a bound.
    pub(super) fn brake_at(&self, v: &crate::vehicle::Vehicle, q_pa: f64) -> [f64; 3] {
        let m = v.moment_authority_n_m(q_pa);
        let by_axis = [m[1], m[2], m[0]];
        std::array::from_fn(|i| {
            (BRAKE_AUTHORITY_SHARE * by_axis[i] / self.inertia_kg_m2[i]).max(self.brake_rad_s2[i])
        })
    }

    /// The command model's angle bounds with the path guard's: the bank's magnitude and the
    /// AOA's floor tightened, and the AOA's ceiling lowered to `alpha_ceiling_rad` (the load
    /// factor's, [`PathGuard::alpha_ceiling`](crate::guidance::path_guard::PathGuard::alpha_ceiling)),
    /// never past the other side of the box.
    pub(super) fn with_guard(
        &self,
        g: &GuardBounds,
        alpha_ceiling_rad: f64,
    ) -> ([f64; 3], [f64; 3]) {
        let (mut lo, mut hi) = (self.cmd_lo, self.cmd_hi);
        hi[0] = hi[0].min(alpha_ceiling_rad).max(lo[0]);
        if g.acts() {
            hi[2] = hi[2].min(g.bank_max_rad);
            lo[2] = lo[2].max(-g.bank_max_rad);
            lo[0] = lo[0].max(g.alpha_min_rad).min(hi[0]);
        }
        (lo, hi)
    }
}

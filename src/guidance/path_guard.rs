//! Path-limit protection of the guidance command: the heating rate, dynamic pressure and load
//! factor limits of eq. 5 held by the flow-angle command itself, with priority over tracking.
//!
//! The LQR (eqs. 19–26) corrects a tracking error as if no limit existed: a vehicle below its
//! reference is pulled back up and one above it pushed down, and a push-down that overshoots
//! on a reference riding the heating limit flies straight into denser air. Entry guidance
//! practice (the Shuttle's constant-heat-rate and constant-drag phases, quasi-equilibrium
//! glide guidance) turns each of these limits into a floor on the altitude for the current
//! speed: with ρ = ρ0·e^(−h/hs),
//!
//! - heating  Q = K_Q·√ρ·V^3.15 ≤ Q_max  ⇔ ρ ≤ (Q_max / (K_Q·V^3.15))²,
//! - pressure q = ½ρV² ≤ q_max           ⇔ ρ ≤ 2·q_max / V²,
//! - load     n = q·S·√(C_L²+C_D²)/(m·g0) ≤ n_max ⇔ ρ ≤ 2·n_max·m·g0 / (V²·S·C_R(α)),
//!
//! so the most restrictive density ρ* (each limit less its margin) gives the altitude margin
//! b = hs·ln(ρ*/ρ(h)) = h − h_floor(V), in metres, ≥ 0 inside every limit. b has relative
//! degree two in the bank angle (the lift's vertical part L·cos σ enters γ̇, eq. 1), and the
//! guard keeps the second-order barrier condition b̈ + 2ζω·ḃ + ω²·b ≥ 0 (a high-order control
//! barrier function): b then cannot cross zero faster than a critically damped approach
//! allows, and a margin already lost is recovered at the same rate. The condition is affine in
//! cos σ, so it is a lower bound on cos σ: an upper bound on |σ|. Where even wings-level lift
//! is not enough, it raises the angle of attack's floor (more lift at the cost of drag, which
//! slows the vehicle and lowers the heating too), except when the load factor is the limit
//! that binds, which more α would only raise.
//!
//! The guard knows the atmosphere of the model only: the truth's density differs by the
//! campaign's density factor, which the coefficient estimator cannot separate from the
//! aerodynamic factors. A campaign sizes the margins from its dispersions
//! (docs/guidance.md).

use crate::dynamics::idx;
use crate::dynamics::point_mass::PointMassTerms;
use crate::vehicle::{CoeffFactors, HEATING_K_Q, Vehicle};
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// The heating exponent of V in Q = K_Q·√ρ·V^3.15, doubled: ln ρ_Q* = const − 6.3·ln V.
const HEAT_DENSITY_SPEED_EXPONENT: f64 = 6.3;
/// ln ρ_q* = const − 2·ln V for the dynamic pressure (and, at fixed α, the load factor).
const PRESSURE_DENSITY_SPEED_EXPONENT: f64 = 2.0;

/// The guard's settings (`[guidance.path_guard]` of a flight file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PathGuardSettings {
    /// Whether the guard acts.
    pub enabled: bool,
    /// The guard holds the model's heating rate below (1 − margin)·Q_max.
    pub heat_rate_margin: f64,
    /// The same for the dynamic pressure, of q_max.
    pub dynamic_pressure_margin: f64,
    /// The same for the load factor, of n_max.
    pub load_factor_margin: f64,
    /// Natural frequency ω of the barrier's second-order condition, rad/s.
    pub bandwidth_rad_s: f64,
    /// Damping ratio ζ of that condition.
    pub damping: f64,
    /// Whether the guard may raise the AOA's floor when wings-level lift is not enough.
    pub raise_alpha: bool,
    /// Whether the command's AOA is also capped where the estimated load factor at the
    /// current dynamic pressure reaches (1 − `load_factor_margin`)·n_max
    /// ([`load_factor_alpha_ceiling`]). The altitude floor cannot hold that limit alone: deep
    /// in the atmosphere the LQR raises α to bleed a speed error, and the load factor follows
    /// α at once, before any altitude moves.
    pub cap_alpha_for_load: bool,
    /// Fastest change of the bank bound, deg/s: the bound moves the command no faster than
    /// the vehicle can roll, and the navigation noise in the barrier's rates does not reach
    /// the attitude loop as a chattering bound.
    pub bank_rate_deg_s: f64,
    /// Fastest change of the AOA floor, deg/s.
    pub alpha_rate_deg_s: f64,
}

impl Default for PathGuardSettings {
    /// Off unless a flight asks for it (the dispersion campaigns do): with the paper's
    /// coefficient-error scenario (C_D +10 %, C_L0 −20 %, nominal guidance) the guard's
    /// interventions and the LQR feed a phugoid that loses the vehicle, where without it the
    /// flight completes 2 km off (docs/guidance.md). When on: the vehicle's own limits, and
    /// a 10 s time constant, slower than the attitude loop (bank slews of tens of degrees
    /// take 5–10 s at the 5 °/s rate limit), faster than the phugoid (≈ 200 s) that carries a
    /// tracking overshoot into denser air; 20 s acts earlier and longer against the LQR and
    /// loses more flights, 5 s acts too late for the bank to follow (docs/guidance.md).
    fn default() -> Self {
        Self {
            enabled: false,
            heat_rate_margin: 0.0,
            dynamic_pressure_margin: 0.0,
            load_factor_margin: 0.0,
            bandwidth_rad_s: 0.1,
            damping: 1.0,
            raise_alpha: true,
            cap_alpha_for_load: false,
            bank_rate_deg_s: 5.0,
            alpha_rate_deg_s: 2.0,
        }
    }
}

crate::input::bounded_settings!(PathGuardSettings {
    heat_rate_margin: closed(0.0, 0.5, "a share of the limit"),
    dynamic_pressure_margin: closed(0.0, 0.5, "a share of the limit"),
    load_factor_margin: closed(0.0, 0.5, "a share of the limit"),
    bandwidth_rad_s: closed(1e-3, 1.0, "below the attitude loop's"),
    bank_rate_deg_s: closed(0.1, 100.0, "a command rate"),
    alpha_rate_deg_s: closed(0.1, 100.0, "a command rate"),
    damping: closed(0.1, 10.0, "the barrier's ζ"),
});

/// Which path limit sets the altitude floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BindingLimit {
    /// Heating rate.
    HeatRate,
    /// Dynamic pressure.
    DynamicPressure,
    /// Load factor.
    LoadFactor,
}

/// What the guard asks of the command at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardBounds {
    /// Upper bound on |σ_c|, rad (π/2 or more: none).
    pub bank_max_rad: f64,
    /// Lower bound on α_c, rad (−∞: none).
    pub alpha_min_rad: f64,
}

impl GuardBounds {
    /// No bound.
    pub const NONE: Self = Self {
        bank_max_rad: f64::INFINITY,
        alpha_min_rad: f64::NEG_INFINITY,
    };

    /// Whether the guard restricts the command.
    pub fn acts(&self) -> bool {
        self.bank_max_rad < FRAC_PI_2 || self.alpha_min_rad.is_finite()
    }

    /// Whether an AOA and bank (rad) lie on a bound or beyond it: the guard then decides the
    /// command, where a bound that exists but is not reached leaves it to the tracking.
    pub fn binds(&self, alpha_rad: f64, bank_rad: f64) -> bool {
        // A command held on a bound sits on it to rounding; the bound itself moves between
        // guidance periods by at most its rate, so a hair's tolerance is enough.
        const ON_BOUND_RAD: f64 = 1e-6;
        bank_rad.abs() >= self.bank_max_rad - ON_BOUND_RAD
            || alpha_rad <= self.alpha_min_rad + ON_BOUND_RAD
    }

    /// A reference AOA and bank (rad) held within the bounds.
    pub fn bound_reference(&self, alpha_rad: f64, bank_rad: f64) -> (f64, f64) {
        (
            alpha_rad.max(self.alpha_min_rad),
            bank_rad.clamp(-self.bank_max_rad, self.bank_max_rad),
        )
    }
}

/// The guard in a flight: the barrier's bounds, moved no faster than the settings' rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathGuard {
    settings: PathGuardSettings,
    bounds: GuardBounds,
}

impl PathGuard {
    /// A guard that does not yet bound anything.
    pub fn new(settings: PathGuardSettings) -> Self {
        Self {
            settings,
            bounds: GuardBounds::NONE,
        }
    }

    /// The bounds in force.
    pub fn bounds(&self) -> &GuardBounds {
        &self.bounds
    }

    /// The AOA ceiling of the load factor at the navigation state `nav` (its dynamic
    /// pressure and speed; [`load_factor_alpha_ceiling`] with the margin's n_max), rad; +∞
    /// unless the guard acts and caps the AOA.
    pub fn alpha_ceiling(&self, vehicle: &Vehicle, eta: &CoeffFactors, nav: &[f64; 6]) -> f64 {
        let s = &self.settings;
        if !(s.enabled && s.cap_alpha_for_load) {
            return f64::INFINITY;
        }
        let v_mps = nav[idx::V];
        let q_pa = crate::vehicle::dynamic_pressure_pa(vehicle, nav[idx::R], v_mps);
        let n_allowed = (1.0 - s.load_factor_margin) * vehicle.limits.load_factor_max;
        load_factor_alpha_ceiling(vehicle, eta, q_pa, v_mps, n_allowed)
    }

    /// New bounds after `dt_s` at the navigation state `nav` with the command's AOA and bank
    /// `command_rad` (α_c, σ_c), along the reference point `reference` (its point-mass state
    /// and its α, σ): the barrier's ([`guard_bounds`]), reached at the settings' rates. A
    /// bound that starts to bind starts from the command itself, so the command moves
    /// continuously.
    ///
    /// The reference is planned to its own margins and may approach the floor faster than
    /// the barrier's bandwidth allows (a reference that rides a limit meets it tangentially,
    /// and no linear barrier admits that): the guard then asks the vehicle for no more than
    /// the reference itself does, ψ ≥ min(0, ψ_ref), and acts on the vehicle's deviation
    /// towards the floor, not on the plan.
    pub fn update(
        &mut self,
        vehicle: &Vehicle,
        eta: &CoeffFactors,
        nav: &[f64; 6],
        command_rad: [f64; 2],
        reference: (&[f64; 6], [f64; 2]),
        dt_s: f64,
    ) -> GuardBounds {
        let s = &self.settings;
        if !s.enabled {
            // Nothing to evaluate on the guidance's hot path.
            return self.bounds;
        }
        let [alpha_c, bank_c] = command_rad;
        let (x_ref, [alpha_ref, bank_ref]) = reference;
        let level = barrier(s, vehicle, eta, x_ref, alpha_ref)
            .map_or(0.0, |b| b.residual(bank_ref).min(0.0));
        let target = guard_bounds(s, vehicle, eta, nav, alpha_c, level);
        let prev = self.bounds;
        let bank_step = s.bank_rate_deg_s.to_radians() * dt_s;
        let bank_target = target.bank_max_rad.min(FRAC_PI_2);
        let bank = if bank_target < prev.bank_max_rad {
            bank_target.max(prev.bank_max_rad.min(bank_c.abs()) - bank_step)
        } else {
            bank_target.min(prev.bank_max_rad + bank_step)
        };
        let alpha_step = s.alpha_rate_deg_s.to_radians() * dt_s;
        let alpha = if target.alpha_min_rad > prev.alpha_min_rad {
            target
                .alpha_min_rad
                .min(prev.alpha_min_rad.max(alpha_c) + alpha_step)
        } else {
            let lowered = target.alpha_min_rad.max(prev.alpha_min_rad - alpha_step);
            if lowered < alpha_c && !target.alpha_min_rad.is_finite() {
                f64::NEG_INFINITY
            } else {
                lowered
            }
        };
        self.bounds = GuardBounds {
            bank_max_rad: if bank >= FRAC_PI_2 {
                f64::INFINITY
            } else {
                bank
            },
            alpha_min_rad: alpha,
        };
        self.bounds
    }
}

/// The most restrictive density ρ* of the three limits (less their margins) at speed `v_mps`
/// and AOA `alpha_rad`, kg/m³, with the limit that sets it and its speed exponent
/// −d ln ρ*/d ln V.
pub fn limiting_density(
    s: &PathGuardSettings,
    vehicle: &Vehicle,
    eta: &CoeffFactors,
    v_mps: f64,
    alpha_rad: f64,
) -> (f64, BindingLimit, f64) {
    let lim = &vehicle.limits;
    let q_per_rho = 0.5 * v_mps * v_mps;
    let heat = ((1.0 - s.heat_rate_margin) * lim.heat_rate_max_w_m2
        / (HEATING_K_Q * v_mps.powf(3.15)))
    .powi(2);
    let pressure = (1.0 - s.dynamic_pressure_margin) * lim.dynamic_pressure_max_pa / q_per_rho;
    let cl = vehicle.aero.cl(alpha_rad, v_mps, eta);
    let cd = vehicle.aero.cd(alpha_rad, v_mps, eta);
    let load =
        (1.0 - s.load_factor_margin) * lim.load_factor_max * vehicle.mass_kg * vehicle.earth.g0()
            / (q_per_rho * vehicle.s_ref_m2 * cl.hypot(cd));
    let mut best = (heat, BindingLimit::HeatRate, HEAT_DENSITY_SPEED_EXPONENT);
    for (rho, which) in [
        (pressure, BindingLimit::DynamicPressure),
        (load, BindingLimit::LoadFactor),
    ] {
        if rho < best.0 {
            best = (rho, which, PRESSURE_DENSITY_SPEED_EXPONENT);
        }
    }
    best
}

/// The barrier condition at one state: ψ = b̈ + 2ζω·ḃ + ω²·b, affine in cos σ through the
/// lift's vertical part, ψ = offset + gain·cos σ, m/s². The guard keeps ψ ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Barrier {
    /// The altitude margin b above the floor, m.
    pub margin_m: f64,
    /// The limit that sets the floor.
    pub binding: BindingLimit,
    /// ψ at cos σ = 0, m/s².
    pub offset_mps2: f64,
    /// dψ/d(cos σ), m/s² (positive: lift up raises the margin).
    pub gain_mps2: f64,
}

impl Barrier {
    /// ψ at bank `sigma_rad`, m/s².
    pub fn residual(&self, sigma_rad: f64) -> f64 {
        self.offset_mps2 + self.gain_mps2 * sigma_rad.cos()
    }
}

/// The barrier at the point-mass state `x` (r, θ, φ, V, γ, ψ) with AOA `alpha_rad` and the
/// factors `eta`; None where the lift does not act upwards (no bank can help).
pub fn barrier(
    s: &PathGuardSettings,
    vehicle: &Vehicle,
    eta: &CoeffFactors,
    x: &[f64; 6],
    alpha_rad: f64,
) -> Option<Barrier> {
    let (r, v, gamma) = (x[idx::R], x[idx::V], x[idx::GAMMA]);
    let hs = vehicle.atmosphere.scale_height_m;
    let h = r - vehicle.earth.radius_m;
    let (rho_star, binding, c) = limiting_density(s, vehicle, eta, v, alpha_rad);
    let margin_m = hs * (rho_star / vehicle.atmosphere.density(h)).ln();
    let (l, d) = vehicle.lift_drag(r, v, alpha_rad, eta);
    let terms = PointMassTerms::new(vehicle, x);
    // Eq. 1 with the lift all horizontal (cos σ = 0): γ̇ = γ̇0 + L·cos σ/(m·V).
    let rhs0 = terms.rhs(vehicle, l, d, (1.0, 0.0));
    let (v_dot, gamma_dot0) = (rhs0[3], rhs0[4]);
    let (sg, cg) = gamma.sin_cos();
    let h_dot = v * sg;
    // The floor falls with the speed: h_floor = const + c·hs·ln V.
    let margin_rate = h_dot - c * hs * v_dot / v;
    // b̈ = ḧ − c·hs·(V̈/V − (V̇/V)²), ḧ = V̇ sin γ + V cos γ·γ̇, and V̈ from the drag's
    // density and speed dependence and gravity's along-path part (the aerodynamic
    // coefficients' slow change left out): affine in γ̇, b̈ = a0 + a1·γ̇.
    let drag_accel = d / vehicle.mass_kg;
    let g = terms.gravity_mps2();
    let v_ddot_free = -drag_accel * (-h_dot / hs + 2.0 * v_dot / v);
    let a0 = v_dot * sg - c * hs * (v_ddot_free / v - (v_dot / v).powi(2));
    let a1 = cg * (v + c * hs * g / v);
    let lift_accel = l / vehicle.mass_kg;
    if !(lift_accel > 0.0 && a1 > 0.0) {
        return None;
    }
    let out = Barrier {
        margin_m,
        binding,
        offset_mps2: a0 + a1 * gamma_dot0 - required_margin_accel(s, margin_m, margin_rate),
        gain_mps2: a1 * lift_accel / v,
    };
    (out.offset_mps2.is_finite() && out.gain_mps2.is_finite()).then_some(out)
}

/// The least b̈ the barrier admits at margin `b_m` and margin rate `b_dot_mps`, m/s²: the
/// second-order barrier b̈ + 2ζω·ḃ + ω²·b ≥ 0.
fn required_margin_accel(s: &PathGuardSettings, b_m: f64, b_dot_mps: f64) -> f64 {
    let w = s.bandwidth_rad_s;
    -(2.0 * s.damping * w * b_dot_mps + w * w * b_m)
}

/// The guard's bounds on the command at the navigation state `nav` (r, θ, φ, V, γ, ψ) with
/// the command's AOA `alpha_rad` and the guidance's factors `eta`, for the barrier condition
/// ψ ≥ `level_mps2` (0: the plain barrier; below 0: as far as the reference itself goes, see
/// [`PathGuard::update`]); [`GuardBounds::NONE`] when it holds at every bank the vehicle
/// may fly.
pub fn guard_bounds(
    s: &PathGuardSettings,
    vehicle: &Vehicle,
    eta: &CoeffFactors,
    nav: &[f64; 6],
    alpha_rad: f64,
    level_mps2: f64,
) -> GuardBounds {
    if !s.enabled {
        return GuardBounds::NONE;
    }
    let Some(b) = barrier(s, vehicle, eta, nav, alpha_rad) else {
        return GuardBounds::NONE;
    };
    let cos_min = (level_mps2 - b.offset_mps2) / b.gain_mps2;
    let bank_limit = vehicle.limits.bank_max_deg.to_radians();
    if cos_min <= bank_limit.cos() || !cos_min.is_finite() {
        return GuardBounds::NONE;
    }
    let mut out = GuardBounds {
        bank_max_rad: cos_min.min(1.0).acos(),
        ..GuardBounds::NONE
    };
    if s.raise_alpha && cos_min > 1.0 && b.binding != BindingLimit::LoadFactor {
        out.alpha_min_rad = alpha_for_lift(vehicle, eta, nav[idx::V], alpha_rad, cos_min);
    }
    out
}

/// The largest AOA, rad, at which the load factor q·S·√(C_L²+C_D²)/(m·g0) (eq. 5) at the
/// dynamic pressure `q_pa` and speed `v_mps`, with the factors `eta`, stays at or below
/// `n_allowed`: +∞ where the vehicle's whole AOA range does, its lower AOA limit where none of
/// it does. C_R = √(C_L²+C_D²) grows with α over the upper part of the range only (C_L
/// crosses zero near the lower limit), so the ceiling is searched down from the upper limit:
/// 0.5° steps to the first AOA inside, then bisection to 10⁻⁴ rad.
pub fn load_factor_alpha_ceiling(
    vehicle: &Vehicle,
    eta: &CoeffFactors,
    q_pa: f64,
    v_mps: f64,
    n_allowed: f64,
) -> f64 {
    let lim = &vehicle.limits;
    let (lo, hi) = (
        lim.alpha_min_deg.to_radians(),
        lim.alpha_max_deg.to_radians(),
    );
    let per_cr = q_pa * vehicle.s_ref_m2 / (vehicle.mass_kg * vehicle.earth.g0());
    let inside = |a: f64| {
        let cr = vehicle
            .aero
            .cl(a, v_mps, eta)
            .hypot(vehicle.aero.cd(a, v_mps, eta));
        per_cr * cr <= n_allowed
    };
    if inside(hi) {
        return f64::INFINITY;
    }
    let step = 0.5_f64.to_radians();
    let mut above = hi;
    let mut a = hi - step;
    while a > lo && !inside(a) {
        above = a;
        a -= step;
    }
    let a = a.max(lo);
    if !inside(a) {
        return lo;
    }
    let (mut ok, mut bad) = (a, above);
    while bad - ok > 1e-4 {
        let mid = 0.5 * (ok + bad);
        if inside(mid) {
            ok = mid;
        } else {
            bad = mid;
        }
    }
    ok
}

/// The AOA whose lift coefficient is `factor` times that at `alpha_rad` (C_L is affine in α,
/// eq. 12), rad.
fn alpha_for_lift(
    vehicle: &Vehicle,
    eta: &CoeffFactors,
    v_mps: f64,
    alpha_rad: f64,
    factor: f64,
) -> f64 {
    let a = &vehicle.aero;
    let cl_now = a.cl(alpha_rad, v_mps, eta);
    let slope = a.cl(1.0, v_mps, eta) - a.cl(0.0, v_mps, eta);
    alpha_rad + (factor - 1.0) * cl_now / slope
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The altitude of the floor at `v_mps` and AOA `alpha_rad`, m.
    fn floor_m(s: &PathGuardSettings, v: &Vehicle, v_mps: f64, alpha_rad: f64) -> f64 {
        let (rho, _, _) = limiting_density(s, v, &CoeffFactors::NOMINAL, v_mps, alpha_rad);
        v.atmosphere.scale_height_m * (v.atmosphere.rho0_kg_m3 / rho).ln()
    }

    /// The default settings, switched on.
    fn on() -> PathGuardSettings {
        PathGuardSettings {
            enabled: true,
            ..Default::default()
        }
    }

    #[test]
    fn a_guard_switched_off_bounds_nothing() {
        let v = vehicle();
        let below_and_falling = state(&v, 40e3, 6000.0, -0.01);
        let off = PathGuardSettings::default();
        assert!(!off.enabled);
        let b = guard_bounds(
            &off,
            &v,
            &CoeffFactors::NOMINAL,
            &below_and_falling,
            0.3,
            0.0,
        );
        assert!(!b.acts());
        assert!(
            guard_bounds(
                &on(),
                &v,
                &CoeffFactors::NOMINAL,
                &below_and_falling,
                0.3,
                0.0
            )
            .acts()
        );
    }

    fn vehicle() -> Vehicle {
        Vehicle::default()
    }

    /// The state at altitude `h_m`, speed `v_mps` and flight-path angle `gamma_rad`, heading
    /// east at the equator.
    fn state(v: &Vehicle, h_m: f64, v_mps: f64, gamma_rad: f64) -> [f64; 6] {
        [
            v.earth.radius_m + h_m,
            0.0,
            0.0,
            v_mps,
            gamma_rad,
            std::f64::consts::FRAC_PI_2,
        ]
    }

    #[test]
    fn the_floor_is_where_the_limit_is_reached() {
        // At b = 0 the model's heating rate equals the limit less the margin.
        let v = vehicle();
        let s = PathGuardSettings {
            heat_rate_margin: 0.05,
            ..on()
        };
        let (rho, which, c) = limiting_density(&s, &v, &CoeffFactors::NOMINAL, 6000.0, 0.2);
        assert_eq!(which, BindingLimit::HeatRate);
        assert_eq!(c, 6.3);
        let q = HEATING_K_Q * rho.sqrt() * 6000f64.powf(3.15);
        assert!((q / (0.95 * v.limits.heat_rate_max_w_m2) - 1.0).abs() < 1e-12);
        // At 2000 m/s the dynamic pressure binds first.
        let (rho, which, _) = limiting_density(&s, &v, &CoeffFactors::NOMINAL, 2000.0, 0.2);
        assert_eq!(which, BindingLimit::DynamicPressure);
        assert!((0.5 * rho * 4e6 / v.limits.dynamic_pressure_max_pa - 1.0).abs() < 1e-12);
    }

    #[test]
    fn far_above_the_floor_the_guard_leaves_the_command_alone() {
        let v = vehicle();
        let s = on();
        let b = guard_bounds(
            &s,
            &v,
            &CoeffFactors::NOMINAL,
            &state(&v, 65e3, 6000.0, 0.0),
            0.3,
            0.0,
        );
        assert!(!b.acts());
    }

    #[test]
    fn a_bound_binds_only_the_commands_that_reach_it() {
        let b = GuardBounds {
            bank_max_rad: 40f64.to_radians(),
            alpha_min_rad: 20f64.to_radians(),
        };
        assert!(b.acts());
        // Inside both bounds: the bound exists, the tracking keeps the command.
        assert!(!b.binds(25f64.to_radians(), (-39.9f64).to_radians()));
        // On the bank bound, either side, and beyond it.
        assert!(b.binds(25f64.to_radians(), (-40f64).to_radians()));
        assert!(b.binds(25f64.to_radians(), 55f64.to_radians()));
        // On the AOA floor, and below it.
        assert!(b.binds(20f64.to_radians(), 0.0));
        assert!(b.binds(10f64.to_radians(), 0.0));
        // No bound binds nothing.
        assert!(!GuardBounds::NONE.binds(-0.5, 1.5));
    }

    #[test]
    fn below_the_floor_and_falling_it_asks_for_lift_up() {
        let v = vehicle();
        let s = on();
        let eta = CoeffFactors::NOMINAL;
        let h_floor = floor_m(&s, &v, 6000.0, 0.3);
        // 300 m below the floor, descending at 20 m/s: no bank can be allowed that loses lift.
        let below = state(&v, h_floor - 300.0, 6000.0, -20.0 / 6000.0);
        let b = guard_bounds(&s, &v, &eta, &below, 0.3, 0.0);
        assert!(b.acts());
        let margin = barrier(&s, &v, &eta, &below, 0.3)
            .expect("lift acts")
            .margin_m;
        assert!((margin + 300.0).abs() < 1e-6, "{margin}");
        assert!(b.bank_max_rad < 0.5, "{}", b.bank_max_rad);
        // 2 km above it, level: the barrier allows any bank.
        let b = guard_bounds(
            &s,
            &v,
            &eta,
            &state(&v, h_floor + 2000.0, 6000.0, 0.0),
            0.3,
            0.0,
        );
        assert!(!b.acts());
    }

    #[test]
    fn the_barrier_condition_holds_at_the_bound() {
        // Flying exactly the bound's bank, b̈ + 2ζω ḃ + ω² b = 0 (b̈ from central differences
        // of b along eq. 1, an independent evaluation of the same quantity).
        let v = vehicle();
        let s = on();
        let eta = CoeffFactors::NOMINAL;
        let alpha = 0.3;
        let x0 = state(
            &v,
            floor_m(&s, &v, 6000.0, alpha) + 200.0,
            6000.0,
            -15.0 / 6000.0,
        );
        let bound = guard_bounds(&s, &v, &eta, &x0, alpha, 0.0);
        assert!(bound.acts() && bound.bank_max_rad < 1.5);
        let sigma = bound.bank_max_rad;
        let margin = |x: &[f64; 6]| {
            let (rho, _, _) = limiting_density(&s, &v, &eta, x[idx::V], alpha);
            v.atmosphere.scale_height_m
                * (rho / v.atmosphere.density(x[idx::R] - v.earth.radius_m)).ln()
        };
        let step = |x: &[f64; 6], dt: f64| {
            // RK4 of eq. 1 at fixed α and σ.
            let f = |y: &[f64; 6]| crate::dynamics::point_mass_rhs(&v, y, alpha, sigma, &eta);
            let add = |y: &[f64; 6], k: &[f64; 6], a: f64| -> [f64; 6] {
                std::array::from_fn(|i| y[i] + a * k[i])
            };
            let k1 = f(x);
            let k2 = f(&add(x, &k1, dt / 2.0));
            let k3 = f(&add(x, &k2, dt / 2.0));
            let k4 = f(&add(x, &k3, dt));
            std::array::from_fn(|i| x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
        };
        let dt = 0.5;
        let (bm, b0, bp) = (margin(&step(&x0, -dt)), margin(&x0), margin(&step(&x0, dt)));
        let (bd, bdd) = ((bp - bm) / (2.0 * dt), (bp - 2.0 * b0 + bm) / (dt * dt));
        let (k1, k0) = (
            2.0 * s.damping * s.bandwidth_rad_s,
            s.bandwidth_rad_s.powi(2),
        );
        let residual = bdd + k1 * bd + k0 * b0;
        // The terms are each of order 0.5 m/s²; the neglected coefficient change is ~1 %.
        assert!(
            residual.abs() < 0.01 * (bdd.abs() + (k1 * bd).abs() + (k0 * b0).abs()),
            "{residual} {bdd} {bd} {b0}"
        );
    }

    /// At run 848's flight condition (about 90 kPa at 3.3 km/s: docs/guidance.md) the ceiling
    /// is the AOA where the vehicle's own load factor (eq. 5, `Vehicle::path_quantities`, from
    /// the radius rather than the dynamic pressure) reaches 95 % of the 3 g limit, 2.85.
    #[test]
    fn the_alpha_ceiling_is_where_the_load_factor_reaches_its_limit() {
        let v = vehicle();
        let eta = CoeffFactors::NOMINAL;
        let (r, speed) = (v.earth.radius_m + 31_000.0, 3300.0);
        let n_at = |a: f64| v.path_quantities(r, speed, a, &eta).load_factor;
        let q = v.path_quantities(r, speed, 0.0, &eta).dynamic_pressure_pa;
        assert!((80e3..100e3).contains(&q), "{q}");
        let a = load_factor_alpha_ceiling(&v, &eta, q, speed, 2.85);
        assert!(a.is_finite() && a > 0.0, "{a}");
        assert!((n_at(a) - 2.85).abs() < 2e-3, "{}", n_at(a));
        assert!(n_at(a + 0.01) > 2.85);
        // At the dynamic pressure of high altitude the whole AOA range is inside.
        assert_eq!(
            load_factor_alpha_ceiling(&v, &eta, 5_000.0, 6000.0, 2.85),
            f64::INFINITY
        );
        // The guard's ceiling is that of its margin's n_max, and none unless it caps the AOA.
        let capping = PathGuardSettings {
            cap_alpha_for_load: true,
            load_factor_margin: 0.05,
            ..on()
        };
        let n_allowed = (1.0 - capping.load_factor_margin) * v.limits.load_factor_max;
        let nav = state(&v, 31_000.0, speed, 0.0);
        assert_eq!(
            PathGuard::new(capping).alpha_ceiling(&v, &eta, &nav),
            load_factor_alpha_ceiling(&v, &eta, q, speed, n_allowed)
        );
        assert!(
            PathGuard::new(on())
                .alpha_ceiling(&v, &eta, &nav)
                .is_infinite()
        );
    }
}

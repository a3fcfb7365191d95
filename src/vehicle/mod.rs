//! The CAV-H vehicle: parameters, aerodynamics (paper eqs. 3, 4, 12), atmosphere, gravity and
//! the path-constraint quantities (eqs. 5, 6).
//!
//! Everything is SI and radians inside; the only degree-valued fields are the limit fields
//! whose names end in `_deg`, `_deg_s` or `_deg_s2`, because users write them in campaign
//! files. Sources of every default are listed in `docs/vehicle.md`.

use crate::input::{ConfigError, Invalid, Validate, parse_toml, require_finite, require_positive};
use crate::scalar::Real;
use serde::{Deserialize, Serialize};

mod path;
pub use path::{HEATING_K_Q, PathQuantities};

/// Aerodynamic coefficient factors η of eq. 12, ordered as in the UKF state (eq. 11):
/// `[η_D0, η_D1, η_D2, η_L0, η_L1, η_L2]`. All ones is the nominal vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoeffFactors {
    /// η_D0, factor on C_D0.
    pub d0: f64,
    /// η_D1, factor on C_D1·α².
    pub d1: f64,
    /// η_D2, factor on C_D2·e^(C_D3·V).
    pub d2: f64,
    /// η_L0, factor on C_L0.
    pub l0: f64,
    /// η_L1, factor on C_L1·α.
    pub l1: f64,
    /// η_L2, factor on C_L2·e^(C_L3·V).
    pub l2: f64,
}

impl Default for CoeffFactors {
    fn default() -> Self {
        Self::NOMINAL
    }
}

impl CoeffFactors {
    /// The factors' names in [`CoeffFactors::to_array`] order: the one spelling of files,
    /// columns and campaign keys (`eta_d0`, …).
    pub const NAMES: [&'static str; 6] =
        ["eta_d0", "eta_d1", "eta_d2", "eta_l0", "eta_l1", "eta_l2"];

    /// The nominal vehicle, η = 1.
    pub const NOMINAL: Self = Self {
        d0: 1.0,
        d1: 1.0,
        d2: 1.0,
        l0: 1.0,
        l1: 1.0,
        l2: 1.0,
    };

    /// The paper's coefficient-error case (sections 4.3–4.4): C_D +10 % (every drag factor
    /// 1.1) and C_L0 −20 %.
    pub const PAPER_ERRORS: Self = Self {
        d0: 1.1,
        d1: 1.1,
        d2: 1.1,
        l0: 0.8,
        l1: 1.0,
        l2: 1.0,
    };

    /// From the UKF ordering `[η_D0, η_D1, η_D2, η_L0, η_L1, η_L2]` (eq. 11).
    pub fn from_array(a: [f64; 6]) -> Self {
        Self {
            d0: a[0],
            d1: a[1],
            d2: a[2],
            l0: a[3],
            l1: a[4],
            l2: a[5],
        }
    }

    /// To the UKF ordering `[η_D0, η_D1, η_D2, η_L0, η_L1, η_L2]` (eq. 11).
    pub fn to_array(self) -> [f64; 6] {
        [self.d0, self.d1, self.d2, self.l0, self.l1, self.l2]
    }
}

impl Validate for CoeffFactors {
    /// Every factor finite and positive; `path` names the section for the error.
    fn validate(&self) -> Result<(), Invalid> {
        let names = ["d0", "d1", "d2", "l0", "l1", "l2"];
        for (name, v) in names.iter().zip(self.to_array()) {
            require_positive(name, v)?;
        }
        Ok(())
    }
}

/// The CAV-H lift and drag fit, eq. 4, with α in rad and V in m/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AeroModel {
    /// C_L0, constant lift term.
    pub cl0: f64,
    /// C_L1, lift slope, 1/rad.
    pub cl1_per_rad: f64,
    /// C_L2, amplitude of the speed-dependent lift term.
    pub cl2: f64,
    /// C_L3, exponent rate of the speed-dependent lift term, s/m.
    pub cl3_s_per_m: f64,
    /// C_D0, zero-lift drag.
    pub cd0: f64,
    /// C_D1, induced-drag factor on α², 1/rad².
    pub cd1_per_rad2: f64,
    /// C_D2, amplitude of the speed-dependent drag term.
    pub cd2: f64,
    /// C_D3, exponent rate of the speed-dependent drag term, s/m.
    pub cd3_s_per_m: f64,
}

impl Default for AeroModel {
    fn default() -> Self {
        Self {
            cl0: -0.2355,
            cl1_per_rad: 2.9451,
            cl2: 0.2949,
            cl3_s_per_m: -3.3943e-4,
            cd0: 0.0234,
            cd1_per_rad2: 2.3795,
            cd2: 0.3983,
            cd3_s_per_m: -1.0794e-3,
        }
    }
}

impl AeroModel {
    /// Lift coefficient with factors, eq. 12: C_L = η_L0·C_L0 + η_L1·C_L1·α + η_L2·C_L2·e^(C_L3·V).
    #[inline]
    pub fn cl<T: Real>(&self, alpha_rad: T, v_mps: T, eta: &CoeffFactors) -> T {
        self.cl_with(alpha_rad, (v_mps * self.cl3_s_per_m).exp(), eta)
    }

    /// Eq. 12's C_L with its speed exponential e^(C_L3·V) given.
    #[inline]
    pub fn cl_with<T: Real>(&self, alpha_rad: T, exp_cl3_v: T, eta: &CoeffFactors) -> T {
        alpha_rad * (self.cl1_per_rad * eta.l1)
            + exp_cl3_v * (self.cl2 * eta.l2)
            + self.cl0 * eta.l0
    }

    /// Drag coefficient with factors, eq. 12: C_D = η_D0·C_D0 + η_D1·C_D1·α² + η_D2·C_D2·e^(C_D3·V).
    #[inline]
    pub fn cd<T: Real>(&self, alpha_rad: T, v_mps: T, eta: &CoeffFactors) -> T {
        self.cd_with(alpha_rad, (v_mps * self.cd3_s_per_m).exp(), eta)
    }

    /// Eq. 12's C_D with its speed exponential e^(C_D3·V) given.
    #[inline]
    pub fn cd_with<T: Real>(&self, alpha_rad: T, exp_cd3_v: T, eta: &CoeffFactors) -> T {
        alpha_rad * alpha_rad * (self.cd1_per_rad2 * eta.d1)
            + exp_cd3_v * (self.cd2 * eta.d2)
            + self.cd0 * eta.d0
    }

    /// The speed-dependent part of the lift coefficient, C_L2·e^(C_L3·V) (nominal).
    pub fn cl_speed_term(&self, v_mps: f64) -> f64 {
        self.cl2 * (self.cl3_s_per_m * v_mps).exp()
    }
}

/// Exponential atmosphere ρ = ρ0·e^(−h/hs) (the paper's model, below eq. 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Atmosphere {
    /// Sea-level density ρ0, kg/m³.
    pub rho0_kg_m3: f64,
    /// Scale height hs, m.
    pub scale_height_m: f64,
}

impl Default for Atmosphere {
    fn default() -> Self {
        Self {
            rho0_kg_m3: 1.2258,
            scale_height_m: 7254.24,
        }
    }
}

impl Atmosphere {
    /// Density at altitude `h_m`, kg/m³.
    #[inline]
    pub fn density<T: Real>(&self, h_m: T) -> T {
        (h_m * (-1.0 / self.scale_height_m)).exp() * self.rho0_kg_m3
    }
}

/// Spherical rotating Earth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Earth {
    /// Gravitational parameter μ, m³/s².
    pub mu_m3_s2: f64,
    /// Radius R0, m.
    pub radius_m: f64,
    /// Rotation rate ω_e, rad/s.
    pub omega_rad_s: f64,
}

impl Default for Earth {
    fn default() -> Self {
        Self {
            mu_m3_s2: 3.986032e14,
            radius_m: 6_378_137.0,
            omega_rad_s: 7.292115e-5,
        }
    }
}

impl Earth {
    /// Gravity g = μ/r², m/s².
    #[inline]
    pub fn gravity<T: Real>(&self, r_m: T) -> T {
        (r_m * r_m).recip() * self.mu_m3_s2
    }

    /// Surface gravity g0 = μ/R0², the unit of the load factor, m/s².
    pub fn g0(&self) -> f64 {
        self.mu_m3_s2 / (self.radius_m * self.radius_m)
    }
}

/// Path, flow-angle and planning limits (eqs. 5 and 7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Q_max, stagnation heating rate limit, W/m².
    pub heat_rate_max_w_m2: f64,
    /// q_max, dynamic pressure limit, Pa.
    pub dynamic_pressure_max_pa: f64,
    /// n_max, load factor limit, in units of g0.
    pub load_factor_max: f64,
    /// Lower angle-of-attack limit, deg.
    pub alpha_min_deg: f64,
    /// Upper angle-of-attack limit, deg.
    pub alpha_max_deg: f64,
    /// Sideslip magnitude limit, deg.
    pub beta_max_deg: f64,
    /// Bank magnitude limit, deg.
    pub bank_max_deg: f64,
    /// Body-rate magnitude limits (roll, pitch, yaw), deg/s.
    pub body_rate_max_deg_s: [f64; 3],
    /// Planning angular-acceleration limits (roll, pitch, yaw), deg/s²; the planning moment
    /// bounds are inertia × these.
    pub angular_accel_max_deg_s2: [f64; 3],
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            heat_rate_max_w_m2: 2.0e6,
            dynamic_pressure_max_pa: 1.0e5,
            load_factor_max: 3.0,
            alpha_min_deg: -5.0,
            alpha_max_deg: 35.0,
            beta_max_deg: 5.0,
            bank_max_deg: 89.0,
            body_rate_max_deg_s: [5.0, 5.0, 5.0],
            angular_accel_max_deg_s2: [2.0, 0.4, 2.0],
        }
    }
}

/// Control surfaces and their second-order actuators (eq. 3 moments; paper section 3.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorParams {
    /// Natural frequency, rad/s (paper: 10π).
    pub natural_frequency_rad_s: f64,
    /// Damping ratio (paper: 0.707).
    pub damping: f64,
    /// Equivalent deflection limit |δ|, deg.
    pub deflection_max_deg: f64,
    /// Deflection rate limit |δ̇|, deg/s.
    pub deflection_rate_max_deg_s: f64,
    /// Moment effectiveness per radian of deflection (C_mx, C_my, C_nz of eq. 3), 1/rad.
    pub effectiveness_per_rad: [f64; 3],
}

impl Default for ActuatorParams {
    fn default() -> Self {
        Self {
            natural_frequency_rad_s: 10.0 * std::f64::consts::PI,
            damping: 0.707,
            deflection_max_deg: 20.0,
            deflection_rate_max_deg_s: 100.0,
            effectiveness_per_rad: [0.01, 0.01, 0.1],
        }
    }
}

/// Every parameter of the vehicle and its environment, with the defaults of docs/vehicle.md.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Vehicle {
    /// Mass m, kg.
    pub mass_kg: f64,
    /// Reference area S_ref, m².
    pub s_ref_m2: f64,
    /// Reference span b_ref (roll and yaw moments), m.
    pub b_ref_m: f64,
    /// Reference chord c_ref (pitch moment), m.
    pub c_ref_m: f64,
    /// Roll inertia I_xx, kg·m².
    pub ixx_kg_m2: f64,
    /// Pitch inertia I_yy, kg·m².
    pub iyy_kg_m2: f64,
    /// Yaw inertia I_zz, kg·m².
    pub izz_kg_m2: f64,
    /// Lift and drag fit.
    pub aero: AeroModel,
    /// Atmosphere.
    pub atmosphere: Atmosphere,
    /// Earth.
    pub earth: Earth,
    /// Path, flow-angle and planning limits.
    pub limits: Limits,
    /// Control surfaces and actuators.
    pub actuator: ActuatorParams,
}

impl Default for Vehicle {
    fn default() -> Self {
        Self {
            mass_kg: 907.2,
            s_ref_m2: 0.4839,
            b_ref_m: 1.0,
            c_ref_m: 2.0,
            ixx_kg_m2: 45.0,
            iyy_kg_m2: 570.0,
            izz_kg_m2: 570.0,
            aero: AeroModel::default(),
            atmosphere: Atmosphere::default(),
            earth: Earth::default(),
            limits: Limits::default(),
            actuator: ActuatorParams::default(),
        }
    }
}

/// What eq. 3's forces need of the state besides α and the factors: the density and the
/// speed exponentials of eq. 12 (three library calls, most of a force evaluation's cost).
#[derive(Debug, Clone, Copy)]
pub struct AeroTerms<T> {
    /// Speed V, m/s.
    pub v_mps: T,
    /// Density ρ, kg/m³.
    pub rho_kg_m3: T,
    /// e^(C_L3·V).
    pub exp_cl3_v: T,
    /// e^(C_D3·V).
    pub exp_cd3_v: T,
}

impl<T: Real> AeroTerms<T> {
    /// The terms at radius `r_m` and speed `v_mps`.
    #[inline]
    pub fn new(vehicle: &Vehicle, r_m: T, v_mps: T) -> Self {
        let a = &vehicle.aero;
        Self {
            v_mps,
            rho_kg_m3: vehicle.atmosphere.density(r_m - vehicle.earth.radius_m),
            exp_cl3_v: (v_mps * a.cl3_s_per_m).exp(),
            exp_cd3_v: (v_mps * a.cd3_s_per_m).exp(),
        }
    }

    /// Dynamic pressure q = ½ρV², Pa.
    #[inline]
    pub fn dynamic_pressure_pa(&self) -> T {
        self.rho_kg_m3 * self.v_mps * self.v_mps * 0.5
    }

    /// Lift and drag L, D in N at AOA `alpha_rad` with factors `eta` (eqs. 3 and 12).
    #[inline]
    pub fn lift_drag(&self, vehicle: &Vehicle, alpha_rad: T, eta: &CoeffFactors) -> (T, T) {
        let v = self.v_mps;
        let qs = self.rho_kg_m3 * v * v * (0.5 * vehicle.s_ref_m2);
        (
            qs * vehicle.aero.cl_with(alpha_rad, self.exp_cl3_v, eta),
            qs * vehicle.aero.cd_with(alpha_rad, self.exp_cd3_v, eta),
        )
    }
}

impl AeroTerms<f64> {
    /// The terms after a step of `dr_m` in radius to speed `v_mps`, by the exponentials'
    /// addition theorem with series for the increments (see [`crate::scalar::exp_small`]);
    /// `None` when the step is too large for the series.
    #[inline]
    pub fn shifted(&self, vehicle: &Vehicle, dr_m: f64, v_mps: f64) -> Option<Self> {
        use crate::scalar::{exp_small, series_fits};
        let a = &vehicle.aero;
        let dv = v_mps - self.v_mps;
        let args = [
            -dr_m / vehicle.atmosphere.scale_height_m,
            dv * a.cl3_s_per_m,
            dv * a.cd3_s_per_m,
        ];
        if !series_fits(&args) {
            return None;
        }
        Some(Self {
            v_mps,
            rho_kg_m3: self.rho_kg_m3 * exp_small(args[0]),
            exp_cl3_v: self.exp_cl3_v * exp_small(args[1]),
            exp_cd3_v: self.exp_cd3_v * exp_small(args[2]),
        })
    }
}

impl Vehicle {
    /// Read a vehicle from TOML text whose root table holds the vehicle fields; every field
    /// not given keeps its default. Errors name file, line and key.
    pub fn from_toml(file: &str, text: &str) -> Result<Self, ConfigError> {
        let v: Vehicle = parse_toml(file, text)?;
        v.validate()
            .map_err(|e| ConfigError::from_invalid(file, text, e))?;
        Ok(v)
    }

    /// Lift and drag forces L, D in N at radius `r_m`, speed `v_mps`, AOA `alpha_rad` (eq. 3).
    #[inline]
    pub fn lift_drag<T: Real>(&self, r_m: T, v_mps: T, alpha_rad: T, eta: &CoeffFactors) -> (T, T) {
        AeroTerms::new(self, r_m, v_mps).lift_drag(self, alpha_rad, eta)
    }

    /// Control moments (M_x, M_y, M_z) of eq. 3 in N·m from dynamic pressure and equivalent
    /// deflections; `effectiveness_factor` scales each axis (1 = healthy, < 1 = partial failure).
    pub fn control_moments(
        &self,
        dynamic_pressure_pa: f64,
        deflection_rad: [f64; 3],
        effectiveness_factor: [f64; 3],
    ) -> [f64; 3] {
        let qs = dynamic_pressure_pa * self.s_ref_m2;
        let len = [self.b_ref_m, self.c_ref_m, self.b_ref_m];
        let c = self.actuator.effectiveness_per_rad;
        std::array::from_fn(|i| qs * len[i] * c[i] * deflection_rad[i] * effectiveness_factor[i])
    }

    /// Largest moments (N·m) the surfaces give at full deflection at dynamic pressure `q_pa`.
    pub fn moment_authority_n_m(&self, dynamic_pressure_pa: f64) -> [f64; 3] {
        let d = self.actuator.deflection_max_deg.to_radians();
        self.control_moments(dynamic_pressure_pa, [d; 3], [1.0; 3])
    }

    /// Planning moment bounds (M_x, M_y, M_z max of eq. 7): inertia × angular-acceleration
    /// limit, N·m.
    pub fn planning_moment_max_n_m(&self) -> [f64; 3] {
        let a = self.limits.angular_accel_max_deg_s2;
        [
            self.ixx_kg_m2 * a[0].to_radians(),
            self.iyy_kg_m2 * a[1].to_radians(),
            self.izz_kg_m2 * a[2].to_radians(),
        ]
    }

    /// Inertias (I_xx, I_yy, I_zz), kg·m².
    pub fn inertia_kg_m2(&self) -> [f64; 3] {
        [self.ixx_kg_m2, self.iyy_kg_m2, self.izz_kg_m2]
    }
}

impl Validate for Vehicle {
    /// Check every field; the error names the offending field by its dotted path.
    fn validate(&self) -> Result<(), Invalid> {
        let positive = require_positive;
        let finite = require_finite;
        positive("mass_kg", self.mass_kg)?;
        positive("s_ref_m2", self.s_ref_m2)?;
        positive("b_ref_m", self.b_ref_m)?;
        positive("c_ref_m", self.c_ref_m)?;
        positive("ixx_kg_m2", self.ixx_kg_m2)?;
        positive("iyy_kg_m2", self.iyy_kg_m2)?;
        positive("izz_kg_m2", self.izz_kg_m2)?;

        let a = &self.aero;
        for (name, v) in [
            ("aero.cl0", a.cl0),
            ("aero.cl1_per_rad", a.cl1_per_rad),
            ("aero.cl2", a.cl2),
            ("aero.cl3_s_per_m", a.cl3_s_per_m),
            ("aero.cd0", a.cd0),
            ("aero.cd1_per_rad2", a.cd1_per_rad2),
            ("aero.cd2", a.cd2),
            ("aero.cd3_s_per_m", a.cd3_s_per_m),
        ] {
            finite(name, v)?;
        }
        positive("atmosphere.rho0_kg_m3", self.atmosphere.rho0_kg_m3)?;
        positive("atmosphere.scale_height_m", self.atmosphere.scale_height_m)?;
        positive("earth.mu_m3_s2", self.earth.mu_m3_s2)?;
        positive("earth.radius_m", self.earth.radius_m)?;
        finite("earth.omega_rad_s", self.earth.omega_rad_s)?;

        let l = &self.limits;
        positive("limits.heat_rate_max_w_m2", l.heat_rate_max_w_m2)?;
        positive("limits.dynamic_pressure_max_pa", l.dynamic_pressure_max_pa)?;
        positive("limits.load_factor_max", l.load_factor_max)?;
        finite("limits.alpha_min_deg", l.alpha_min_deg)?;
        finite("limits.alpha_max_deg", l.alpha_max_deg)?;
        if l.alpha_min_deg >= l.alpha_max_deg {
            return Err(Invalid::new(
                "limits.alpha_min_deg",
                format!(
                    "must be below limits.alpha_max_deg ({} >= {})",
                    l.alpha_min_deg, l.alpha_max_deg
                ),
            ));
        }
        if l.alpha_min_deg <= -90.0 || l.alpha_max_deg >= 90.0 {
            return Err(Invalid::new(
                "limits.alpha_max_deg",
                "angle-of-attack limits must lie inside (-90, 90) deg",
            ));
        }
        positive("limits.beta_max_deg", l.beta_max_deg)?;
        if l.beta_max_deg >= 90.0 {
            return Err(Invalid::new("limits.beta_max_deg", "must be below 90 deg"));
        }
        positive("limits.bank_max_deg", l.bank_max_deg)?;
        if l.bank_max_deg > 180.0 {
            return Err(Invalid::new(
                "limits.bank_max_deg",
                "must be at most 180 deg",
            ));
        }
        for (i, v) in l.body_rate_max_deg_s.iter().enumerate() {
            positive(&format!("limits.body_rate_max_deg_s.{i}"), *v)?;
        }
        for (i, v) in l.angular_accel_max_deg_s2.iter().enumerate() {
            positive(&format!("limits.angular_accel_max_deg_s2.{i}"), *v)?;
        }

        let act = &self.actuator;
        positive(
            "actuator.natural_frequency_rad_s",
            act.natural_frequency_rad_s,
        )?;
        positive("actuator.damping", act.damping)?;
        positive("actuator.deflection_max_deg", act.deflection_max_deg)?;
        positive(
            "actuator.deflection_rate_max_deg_s",
            act.deflection_rate_max_deg_s,
        )?;
        for (i, v) in act.effectiveness_per_rad.iter().enumerate() {
            positive(&format!("actuator.effectiveness_per_rad.{i}"), *v)?;
        }
        Ok(())
    }
}

/// Altitude above the spherical Earth, m.
#[inline]
pub fn altitude_m(vehicle: &Vehicle, r_m: f64) -> f64 {
    r_m - vehicle.earth.radius_m
}

/// Dynamic pressure q = ½ρV² at radius `r_m` and speed `v_mps`, Pa (what
/// [`AeroTerms::dynamic_pressure_pa`] gives for the same point, bit for bit: the factor ½ is
/// exact in either order).
#[inline]
pub fn dynamic_pressure_pa(vehicle: &Vehicle, r_m: f64, v_mps: f64) -> f64 {
    0.5 * vehicle.atmosphere.density(altitude_m(vehicle, r_m)) * v_mps * v_mps
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_coefficient_check_point() {
        // Paper section 4.3: α = 10°, V = 6000 m/s gives C_L = 0.3170 with an exponential
        // part of 0.038; docs/vehicle.md gives C_D = 0.0965 and L/D = 3.29 there.
        let v = Vehicle::default();
        let a = 10f64.to_radians();
        let cl = v.aero.cl(a, 6000.0, &CoeffFactors::NOMINAL);
        let cd = v.aero.cd(a, 6000.0, &CoeffFactors::NOMINAL);
        assert!((cl - 0.3170).abs() <= 5e-4, "C_L = {cl}");
        assert!((v.aero.cl_speed_term(6000.0) - 0.0385).abs() <= 5e-4);
        assert!((cd - 0.0965).abs() <= 5e-4, "C_D = {cd}");
        assert!((cl / cd - 3.29).abs() <= 0.01, "L/D = {}", cl / cd);
    }

    #[test]
    fn factors_scale_their_own_terms() {
        let v = Vehicle::default();
        let a = 12f64.to_radians();
        let nominal = CoeffFactors::NOMINAL;
        let eta = CoeffFactors {
            d0: 1.1,
            d1: 1.1,
            d2: 1.1,
            l0: 0.8,
            ..nominal
        };
        // C_D +10 % overall when all drag factors are 1.1.
        let cd_ratio = v.aero.cd(a, 5000.0, &eta) / v.aero.cd(a, 5000.0, &nominal);
        assert!((cd_ratio - 1.1).abs() < 1e-12);
        // η_L0 = 0.8 changes C_L by −0.2·C_L0 exactly.
        let dcl = v.aero.cl(a, 5000.0, &eta) - v.aero.cl(a, 5000.0, &nominal);
        assert!((dcl - (-0.2 * v.aero.cl0)).abs() < 1e-12);
    }

    #[test]
    fn planning_moment_bounds_match_design() {
        let m = Vehicle::default().planning_moment_max_n_m();
        assert!((m[0] - 1.57).abs() < 0.01, "{m:?}");
        assert!((m[1] - 3.98).abs() < 0.01, "{m:?}");
        assert!((m[2] - 19.9).abs() < 0.05, "{m:?}");
    }

    #[test]
    fn surfaces_reach_planning_moments_with_margin_at_entry() {
        // The lowest dynamic pressure of the flight is at entry (60 km, 6400 m/s): the
        // vehicle sinks from there and q grows. Require 3× authority over the planning bounds.
        let v = Vehicle::default();
        let rho = v.atmosphere.density(60_000.0);
        let q = 0.5 * rho * 6400.0 * 6400.0;
        let auth = v.moment_authority_n_m(q);
        let need = v.planning_moment_max_n_m();
        for i in 0..3 {
            assert!(
                auth[i] >= 3.0 * need[i],
                "axis {i}: {} < 3 × {}",
                auth[i],
                need[i]
            );
        }
    }
}

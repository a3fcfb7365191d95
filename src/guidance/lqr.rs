//! LQR trajectory-tracking guidance (eqs. 19–26): the 12-state error ΔX against the reference,
//! the exact linearization A, B of the 6-DOF model with the moments as inputs, Q and R by
//! Bryson's rule, and the gains K (ΔU = −K ΔX, eq. 25) scheduled along the reference.
//!
//! The CARE is solved in Bryson-scaled variables (ΔX / ΔX_max, ΔU / ΔU_max), where Q = R = I:
//! the raw problem mixes metres (10⁶) and radians (10⁻³) and the sign iteration would lose
//! digits to the spread.

use super::riccati::{RiccatiError, solve_care};
use crate::dynamics::six_dof_linearization;
use crate::trajectory::Solution;
use crate::vehicle::{CoeffFactors, Vehicle};
use nalgebra::{DMatrix, SMatrix};
use serde::{Deserialize, Serialize};

/// Bryson's-rule weights (eq. 24): Q = diag(1/ΔX_max²), R = diag(1/ΔU_max²). The defaults are
/// the paper's section 4.2 values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrWeights {
    /// Largest acceptable radius error, m (paper: 1000 m).
    pub radius_m: f64,
    /// Largest acceptable along/cross-track position error (longitude and latitude as arc
    /// length on the Earth's radius), m (paper: R0·Δθ = 1000 m).
    pub position_m: f64,
    /// Largest acceptable speed error, m/s (paper: 30 m/s).
    pub speed_mps: f64,
    /// Largest acceptable flight-path and heading error, deg (paper: 0.1°).
    pub path_angle_deg: f64,
    /// Largest acceptable flight-path error alone, deg, where it differs from
    /// `path_angle_deg` (which then holds for the heading only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flight_path_deg: Option<f64>,
    /// Largest acceptable AOA and bank (α, σ) error, deg (paper: 10°).
    pub flow_angle_deg: f64,
    /// Largest acceptable sideslip (β) error, deg. The paper weighs β like α and σ (10°);
    /// then the LQR steers with sideslip at high AOA, where eq. 2 couples β with the bank
    /// rate, although eq. 1 gives β no force: β swings ±2–5°, the bank departs from the
    /// reference, and 4 of 50 noise draws of the online scenario lose the vehicle
    /// (campaigns/online_replan_noise.toml). At 0.5° none does (docs/guidance.md).
    pub sideslip_deg: f64,
    /// Largest acceptable body-rate error, deg/s (paper: 50°/s).
    pub body_rate_deg_s: f64,
    /// Largest acceptable moment updates (ΔM_x, ΔM_y, ΔM_z), N·m (paper: π/45, π/180, π/90).
    pub moment_n_m: [f64; 3],
}

impl Default for LqrWeights {
    fn default() -> Self {
        use std::f64::consts::PI;
        Self {
            radius_m: 1000.0,
            position_m: 1000.0,
            speed_mps: 30.0,
            path_angle_deg: 0.1,
            flight_path_deg: None,
            flow_angle_deg: 10.0,
            sideslip_deg: 0.5,
            body_rate_deg_s: 50.0,
            moment_n_m: [PI / 45.0, PI / 180.0, PI / 90.0],
        }
    }
}

impl LqrWeights {
    /// ΔX_max in the state's SI units (radians for angles), with the Earth radius `r0_m`
    /// turning the position errors into angles.
    pub fn state_max(&self, r0_m: f64) -> [f64; 12] {
        let a = self.path_angle_deg.to_radians();
        let g = self
            .flight_path_deg
            .unwrap_or(self.path_angle_deg)
            .to_radians();
        let f = self.flow_angle_deg.to_radians();
        let b = self.sideslip_deg.to_radians();
        let w = self.body_rate_deg_s.to_radians();
        [
            self.radius_m,
            self.position_m / r0_m,
            self.position_m / r0_m,
            self.speed_mps,
            g,
            a,
            f,
            b,
            f,
            w,
            w,
            w,
        ]
    }

    /// The linearization (eqs. 21–22) at (x, η) in Bryson-scaled variables
    /// x̃ = ΔX / ΔX_max, ũ = ΔU / ΔU_max, where Q = R = I. It does not depend on the moments:
    /// they enter eq. 22 linearly, through Euler's equations only.
    pub fn scaled_system(
        &self,
        vehicle: &Vehicle,
        eta: &CoeffFactors,
        x: &[f64; 12],
    ) -> (SMatrix<f64, 12, 12>, SMatrix<f64, 12, 3>) {
        let (a, b) = six_dof_linearization(vehicle, x, eta);
        let dx = self.state_max(vehicle.earth.radius_m);
        let du = self.moment_n_m;
        (
            SMatrix::from_fn(|i, j| a[(i, j)] * dx[j] / dx[i]),
            SMatrix::from_fn(|i, j| b[(i, j)] * du[j] / dx[i]),
        )
    }

    /// The SI gain K = D_u K̃ D_x⁻¹ of the scaled gain K̃ = B̃ᵀP̃ (eq. 25 with R̃ = I).
    pub fn gain_to_si(
        &self,
        r0_m: f64,
        b_s: &SMatrix<f64, 12, 3>,
        p_s: &SMatrix<f64, 12, 12>,
    ) -> SMatrix<f64, 3, 12> {
        let dx = self.state_max(r0_m);
        let du = self.moment_n_m;
        let k_s = b_s.transpose() * p_s;
        SMatrix::from_fn(|i, j| k_s[(i, j)] * du[i] / dx[j])
    }

    /// The range of every weight (docs/campaigns.md prints them under
    /// `[flight.guidance.weights]` and `[flight.guidance.terminal_weights]`): Bryson's rule
    /// divides by each, and a weight beyond its range asks for an error no flight has.
    pub const BOUNDS: &'static [crate::input::Bound] = &[
        crate::input::Bound::above("radius_m", 0.0, 1e7, "an altitude error, m"),
        crate::input::Bound::above("position_m", 0.0, 1e7, "a position error, m"),
        crate::input::Bound::above("speed_mps", 0.0, 1e4, "a speed error, m/s"),
        crate::input::Bound::above("path_angle_deg", 0.0, 180.0, "an angle error, deg"),
        crate::input::Bound::above("flight_path_deg", 0.0, 180.0, "an angle error, deg"),
        crate::input::Bound::above("flow_angle_deg", 0.0, 90.0, "a flow-angle error, deg"),
        crate::input::Bound::above("sideslip_deg", 0.0, 90.0, "a flow-angle error, deg"),
        crate::input::Bound::above("body_rate_deg_s", 0.0, 1000.0, "a body-rate error, deg/s"),
        crate::input::Bound::above("moment_n_m.0", 0.0, 1e6, "a moment, N·m"),
        crate::input::Bound::above("moment_n_m.1", 0.0, 1e6, "a moment, N·m"),
        crate::input::Bound::above("moment_n_m.2", 0.0, 1e6, "a moment, N·m"),
    ];

    /// Each bounded weight with its value, keyed as in [`Self::BOUNDS`] (the flight-path
    /// weight only when given).
    pub fn bounded(&self) -> Vec<(&'static str, f64)> {
        let mut v = vec![
            ("radius_m", self.radius_m),
            ("position_m", self.position_m),
            ("speed_mps", self.speed_mps),
            ("path_angle_deg", self.path_angle_deg),
            ("flow_angle_deg", self.flow_angle_deg),
            ("sideslip_deg", self.sideslip_deg),
            ("body_rate_deg_s", self.body_rate_deg_s),
            ("moment_n_m.0", self.moment_n_m[0]),
            ("moment_n_m.1", self.moment_n_m[1]),
            ("moment_n_m.2", self.moment_n_m[2]),
        ];
        if let Some(g) = self.flight_path_deg {
            v.push(("flight_path_deg", g));
        }
        v
    }
}

impl crate::input::Validate for LqrWeights {
    /// Check the weights; the error names the field.
    fn validate(&self) -> Result<(), crate::input::Invalid> {
        crate::input::check_bounds(Self::BOUNDS, &self.bounded())
    }
}

/// How a gain was obtained at one knot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GainKind {
    /// The stabilizing CARE solution of the frozen (A, B).
    Care,
    /// (A, B) was not stabilizable at this knot: the CARE of A − εI (a documented standard
    /// remedy: modes the moments cannot reach are treated as slightly stable and left alone).
    Shifted,
}

/// The LQR gain K (3×12, ΔU = −K ΔX) of eq. 25 for the model frozen at (x, η) (at any
/// moments: see [`LqrWeights::scaled_system`]).
pub fn lqr_gain(
    vehicle: &Vehicle,
    eta: &CoeffFactors,
    x: &[f64; 12],
    weights: &LqrWeights,
) -> Result<(SMatrix<f64, 3, 12>, GainKind), RiccatiError> {
    let (a, b) = weights.scaled_system(vehicle, eta, x);
    let a_s = DMatrix::from_column_slice(12, 12, a.as_slice());
    let b_s = DMatrix::from_column_slice(12, 3, b.as_slice());
    let q = DMatrix::<f64>::identity(12, 12);
    let r = DMatrix::<f64>::identity(3, 3);
    let (p, kind) = match solve_care(&a_s, &b_s, &q, &r) {
        Ok(p) => (p, GainKind::Care),
        // Only a system without a stabilizing solution is shifted; bad data and lost accuracy
        // are errors (the schedule counts the shifted knots: `GainSchedule::shifted`).
        Err(e) if e.is_structural() => {
            let shift = SHIFT_PER_S * DMatrix::<f64>::identity(12, 12);
            (solve_care(&(a_s - shift), &b_s, &q, &r)?, GainKind::Shifted)
        }
        Err(e) => return Err(e),
    };
    let p = SMatrix::<f64, 12, 12>::from_column_slice(p.as_slice());
    Ok((weights.gain_to_si(vehicle.earth.radius_m, &b, &p), kind))
}

/// Decay rate given to unreachable modes by the shifted CARE, 1/s: slower than any mode that
/// matters for tracking over a 2000 s flight, fast enough for the sign iteration to separate.
const SHIFT_PER_S: f64 = 1e-3;

/// LQR gains scheduled along a reference: computed at knots spaced `knot_spacing_s` apart
/// (each when the flight first needs it, with the coefficient estimates current then, so the
/// guidance uses what the estimator has learned) and interpolated linearly in time.
#[derive(Debug, Clone)]
pub struct GainSchedule {
    knots_s: Vec<f64>,
    gains: Vec<Option<SMatrix<f64, 3, 12>>>,
    weights: LqrWeights,
    /// Knots whose gain came from the shifted CARE.
    pub shifted: usize,
    /// Knots solved so far.
    pub solved: usize,
}

impl GainSchedule {
    /// A schedule over the reference's time span.
    pub fn new(reference: &Solution<12, 3>, weights: &LqrWeights, knot_spacing_s: f64) -> Self {
        let (t0, tf) = (reference.t0_s, reference.tf_s);
        let n = ((tf - t0) / knot_spacing_s).ceil().max(1.0) as usize;
        let knots_s: Vec<f64> = (0..=n)
            .map(|k| t0 + (tf - t0) * k as f64 / n as f64)
            .collect();
        Self {
            gains: vec![None; knots_s.len()],
            knots_s,
            weights: *weights,
            shifted: 0,
            solved: 0,
        }
    }

    fn gain_at_knot(
        &mut self,
        k: usize,
        vehicle: &Vehicle,
        eta: &CoeffFactors,
        reference: &Solution<12, 3>,
    ) -> Result<SMatrix<f64, 3, 12>, RiccatiError> {
        if let Some(g) = self.gains[k] {
            return Ok(g);
        }
        let t = self.knots_s[k];
        let (g, kind) = lqr_gain(vehicle, eta, &reference.state_at(t), &self.weights)?;
        self.solved += 1;
        if kind == GainKind::Shifted {
            self.shifted += 1;
        }
        self.gains[k] = Some(g);
        Ok(g)
    }

    /// The gain at time `t_s` (clamped to the reference's span).
    pub fn gain(
        &mut self,
        t_s: f64,
        vehicle: &Vehicle,
        eta: &CoeffFactors,
        reference: &Solution<12, 3>,
    ) -> Result<SMatrix<f64, 3, 12>, RiccatiError> {
        let last = self.knots_s.len() - 1;
        let t = t_s.clamp(self.knots_s[0], self.knots_s[last]);
        let k = self
            .knots_s
            .partition_point(|&s| s <= t)
            .saturating_sub(1)
            .min(last.saturating_sub(1));
        let g0 = self.gain_at_knot(k, vehicle, eta, reference)?;
        if last == 0 {
            return Ok(g0);
        }
        let g1 = self.gain_at_knot(k + 1, vehicle, eta, reference)?;
        let w = ((t - self.knots_s[k]) / (self.knots_s[k + 1] - self.knots_s[k])).clamp(0.0, 1.0);
        Ok(g0 * (1.0 - w) + g1 * w)
    }
}

/// The 12-state error ΔX = X − X_ref of eq. 19, with the longitude, heading and bank
/// differences wrapped into (−π, π].
pub fn state_error(x: &[f64; 12], x_ref: &[f64; 12]) -> [f64; 12] {
    std::array::from_fn(|i| {
        let d = x[i] - x_ref[i];
        if matches!(i, 1 | 5 | 8) {
            wrap_pi(d)
        } else {
            d
        }
    })
}

/// The error ΔX the LQR acts on while the path guard binds the command (`path_guard`): the
/// guard owns the vertical channel, so the altitude and flight-path errors are left out. The
/// LQR's own correction of them would add its lift (through α) to the guard's and carry the
/// vehicle past the floor's margin into a phugoid; a bound that exists but is not reached
/// takes nothing from the tracking (with the vertical errors dropped whenever a bound
/// existed, the altitude error grew unchecked for minutes beside the floor: run 210 of the
/// dispersion campaign, 1140–1350 s). The speed error stays: leaving it out too (the AOA
/// then tracks the reference's instead of shedding drag) rescued 1 of the 32 failures of the
/// 1000-run campaign and lost run 335 sooner (docs/guidance.md).
pub fn yield_to_guard(dx: &mut [f64; 12]) {
    use crate::dynamics::idx;
    dx[idx::R] = 0.0;
    dx[idx::GAMMA] = 0.0;
}

/// An angle wrapped into (−π, π].
pub fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::PI;
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w == -PI { PI } else { w }
}

/// Gains K(t) of the finite-horizon LQR along the reference, on a uniform time grid.
///
/// The remedy docs/numerics.md names for what the pointwise CARE of eq. 26 cannot do: the frozen
/// system has a mode the moments barely reach (along-track position: being late can only be
/// made up by flying faster, which the frozen dynamics do not see pay off), so the pointwise
/// gain lets it drift, hundreds of metres over the flight. The Riccati differential equation
///
///   −Ṗ = AᵀP + PA − PBR⁻¹BᵀP + Q,   P(t_f) = Q_f,
///
/// integrated backward along the reference sees the time-varying coupling and the terminal
/// weight Q_f, and plans the correction over the remaining flight.
#[derive(Debug, Clone)]
pub struct GainTable {
    t0_s: f64,
    step_s: f64,
    gains: Vec<SMatrix<f64, 3, 12>>,
}

impl GainTable {
    /// Integrate the Riccati differential equation backward from the reference's final time
    /// with RK4 on a grid of about `step_s`, in Bryson-scaled variables (Q = R = I; Q_f from
    /// `terminal`'s maxima).
    pub fn finite_horizon(
        vehicle: &Vehicle,
        eta: &CoeffFactors,
        reference: &Solution<12, 3>,
        weights: &LqrWeights,
        terminal: &LqrWeights,
        step_s: f64,
    ) -> Result<Self, RiccatiError> {
        let (t0, tf) = (reference.t0_s, reference.tf_s);
        let n = ((tf - t0) / step_s).ceil().max(1.0) as usize;
        let h = (tf - t0) / n as f64;
        let dx = weights.state_max(vehicle.earth.radius_m);
        let dxf = terminal.state_max(vehicle.earth.radius_m);
        let scaled = |t: f64| weights.scaled_system(vehicle, eta, &reference.state_at(t));
        let p_final = SMatrix::<f64, 12, 12>::from_fn(|i, j| {
            if i == j {
                (dx[i] / dxf[i]).powi(2)
            } else {
                0.0
            }
        });
        let r0 = vehicle.earth.radius_m;
        let gains = riccati_backward(scaled, p_final, t0, tf, n, |p, b| {
            weights.gain_to_si(r0, b, p)
        })?;
        Ok(Self {
            t0_s: t0,
            step_s: h,
            gains,
        })
    }

    /// K(t), interpolated linearly (clamped to the table's span).
    pub fn gain(&self, t_s: f64) -> SMatrix<f64, 3, 12> {
        let last = self.gains.len() - 1;
        let s = ((t_s - self.t0_s) / self.step_s).clamp(0.0, last as f64);
        let k = (s.floor() as usize).min(last.saturating_sub(1));
        if last == 0 {
            return self.gains[0];
        }
        let w = s - k as f64;
        self.gains[k] * (1.0 - w) + self.gains[k + 1] * w
    }
}

/// Integrate −Ṗ = AᵀP + PA − PBBᵀP + I (scaled: Q = R = I) backward from P(t_f) = `p_final`
/// on `n` RK4 steps, returning `gain(P, B)` at the n + 1 grid points from t0 to tf.
fn riccati_backward<const N: usize, const M: usize, F, G, K>(
    scaled: F,
    p_final: SMatrix<f64, N, N>,
    t0: f64,
    tf: f64,
    n: usize,
    gain: G,
) -> Result<Vec<K>, RiccatiError>
where
    F: Fn(f64) -> (SMatrix<f64, N, N>, SMatrix<f64, N, M>),
    G: Fn(&SMatrix<f64, N, N>, &SMatrix<f64, N, M>) -> K,
{
    let h = (tf - t0) / n as f64;
    // dP/dτ with τ = t_f − t. P stays symmetric (it starts so, and every stage's increment
    // is exactly symmetric), so AᵀP = (PA)ᵀ: one N×N×N product instead of two, the bulk of
    // a gain table's cost. The products skip A's and B's zeros: eq. 22's A is more than half
    // zeros (θ appears on no right-hand side, Euler's equations see the body rates only) and B
    // has one entry a column, and a zero's product adds nothing to the sums.
    let mut p = (p_final + p_final.transpose()) * 0.5;
    let (mut a1, mut b1) = scaled(tf);
    let mut out = Vec::with_capacity(n + 1);
    out.push(gain(&p, &b1));
    let mut work = RiccatiStep::default();
    for k in (0..n).rev() {
        let t_hi = t0 + h * (k + 1) as f64;
        let (am, bm) = scaled(t_hi - 0.5 * h);
        let (a0, b0) = scaled(t_hi - h);
        work.advance(&mut p, [(&a1, &b1), (&am, &bm), (&a0, &b0)], h);
        if !p.as_slice().iter().all(|v| v.is_finite()) {
            return Err(RiccatiError::NotStabilizable(format!(
                "the Riccati differential equation diverged at t = {:.1} s",
                t_hi - h
            )));
        }
        out.push(gain(&p, &b0));
        (a1, b1) = (a0, b0);
    }
    out.reverse();
    Ok(out)
}

/// One classical RK4 step of the scaled Riccati equation, its stages' matrices kept from step
/// to step: the stages' products write into them in place instead of moving 12×12 matrices
/// by value (a tenth of a gain table's instructions were copies).
struct RiccatiStep<const N: usize, const M: usize> {
    pa: SMatrix<f64, N, N>,
    pb: SMatrix<f64, N, M>,
    stage: SMatrix<f64, N, N>,
    k: [SMatrix<f64, N, N>; 4],
}

impl<const N: usize, const M: usize> Default for RiccatiStep<N, M> {
    fn default() -> Self {
        Self {
            pa: SMatrix::zeros(),
            pb: SMatrix::zeros(),
            stage: SMatrix::zeros(),
            k: [SMatrix::zeros(); 4],
        }
    }
}

/// A linearization (A, B) of eq. 22 in scaled variables.
type Scaled<'a, const N: usize, const M: usize> = (&'a SMatrix<f64, N, N>, &'a SMatrix<f64, N, M>);

impl<const N: usize, const M: usize> RiccatiStep<N, M> {
    /// P after a step of `h` in τ, with (A, B) at the step's start, middle and end; P comes
    /// out exactly symmetric.
    fn advance(&mut self, p: &mut SMatrix<f64, N, N>, ab: [Scaled<'_, N, M>; 3], h: f64) {
        let [start, middle, end] = ab;
        let Self { pa, pb, stage, k } = self;
        let [k1, k2, k3, k4] = k;
        riccati_rate(p, start, pa, pb, k1);
        stage_point(p, k1, 0.5 * h, stage);
        riccati_rate(stage, middle, pa, pb, k2);
        stage_point(p, k2, 0.5 * h, stage);
        riccati_rate(stage, middle, pa, pb, k3);
        stage_point(p, k3, h, stage);
        riccati_rate(stage, end, pa, pb, k4);
        let w = h / 6.0;
        let ks = (k1.as_slice(), k2.as_slice(), k3.as_slice(), k4.as_slice());
        for (i, v) in p.as_mut_slice().iter_mut().enumerate() {
            *v += (ks.0[i] + (ks.1[i] + ks.2[i]) * 2.0 + ks.3[i]) * w;
        }
        for j in 0..N {
            for i in j + 1..N {
                let v = (p[(i, j)] + p[(j, i)]) * 0.5;
                p[(i, j)] = v;
                p[(j, i)] = v;
            }
        }
    }
}

/// An RK4 stage's point `out` = P + c·k.
fn stage_point<const N: usize>(
    p: &SMatrix<f64, N, N>,
    k: &SMatrix<f64, N, N>,
    c: f64,
    out: &mut SMatrix<f64, N, N>,
) {
    for ((v, p), k) in out
        .as_mut_slice()
        .iter_mut()
        .zip(p.as_slice())
        .zip(k.as_slice())
    {
        *v = p + k * c;
    }
}

/// `d` = dP/dτ = AᵀP + PA − PBBᵀP + I of the scaled Riccati equation (eq. 26 with Q = R = I)
/// for a symmetric P: AᵀP = (PA)ᵀ, and the result is formed exactly symmetric. `pa` and `pb`
/// are its products' storage.
fn riccati_rate<const N: usize, const M: usize>(
    p: &SMatrix<f64, N, N>,
    (a, b): Scaled<'_, N, M>,
    pa: &mut SMatrix<f64, N, N>,
    pb: &mut SMatrix<f64, N, M>,
    d: &mut SMatrix<f64, N, N>,
) {
    times_nonzeros(p, a, pa);
    times_nonzeros(p, b, pb);
    for j in 0..N {
        for i in j..N {
            let mut v = pa[(i, j)] + pa[(j, i)];
            for m in 0..M {
                v -= pb[(i, m)] * pb[(j, m)];
            }
            d[(i, j)] = v;
            d[(j, i)] = v;
        }
        d[(j, j)] += 1.0;
    }
}

/// `out` = P·X by the columns of P that X's nonzero entries pick: column j of the product is
/// Σ_k X[k, j]·P[:, k] over X[k, j] ≠ 0. Equal to the dense product but for the order of the
/// sums (rounding); the zeros' products, which add nothing, are not formed.
fn times_nonzeros<const N: usize, const C: usize>(
    p: &SMatrix<f64, N, N>,
    x: &SMatrix<f64, N, C>,
    out: &mut SMatrix<f64, N, C>,
) {
    out.as_mut_slice().fill(0.0);
    let ps = p.as_slice();
    for (j, col) in out.as_mut_slice().chunks_exact_mut(N).enumerate() {
        for (k, pk) in ps.chunks_exact(N).enumerate() {
            let v = x[(k, j)];
            if v != 0.0 {
                for (o, pi) in col.iter_mut().zip(pk) {
                    *o += v * pi;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, SMatrix};

    /// Over a horizon long against the closed loop's time constants, the Riccati differential
    /// equation with constant (A, B) settles on the CARE's stabilizing solution: two independent
    /// formulations of eq. 26 agree.
    #[test]
    fn riccati_differential_equation_settles_on_the_care_solution() {
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let a = SMatrix::<f64, 6, 6>::from_fn(|_, _| 0.5 * rnd());
        let b = SMatrix::<f64, 6, 2>::from_fn(|_, _| rnd());
        let p_care = solve_care(
            &DMatrix::from_column_slice(6, 6, a.as_slice()),
            &DMatrix::from_column_slice(6, 2, b.as_slice()),
            &DMatrix::identity(6, 6),
            &DMatrix::identity(2, 2),
        )
        .expect("stabilizable");
        let ps = riccati_backward(
            |_| (a, b),
            SMatrix::<f64, 6, 6>::zeros(),
            0.0,
            60.0,
            6000,
            |p, _| *p,
        )
        .expect("finite");
        let p0 = DMatrix::from_column_slice(6, 6, ps[0].as_slice());
        let rel = (&p0 - &p_care).norm() / p_care.norm();
        assert!(rel < 1e-8, "relative difference {rel:e}");
        // At the final time P is the terminal weight.
        assert_eq!(ps[6000], SMatrix::<f64, 6, 6>::zeros());
    }

    #[test]
    fn wrap_pi_wraps() {
        use std::f64::consts::PI;
        assert!((wrap_pi(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((wrap_pi(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-15);
        assert_eq!(wrap_pi(PI), PI);
        assert!((wrap_pi(0.1) - 0.1).abs() < 1e-16);
    }
}

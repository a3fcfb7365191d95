//! The 12-state 6-DOF model with the three moments as inputs: the right-hand side F of
//! eqs. 21–22, shared by the truth simulation, the GPM transcription and the LQR linearization.

use super::attitude::{FlowAngleTrig, attitude_rhs_with_trig};
use super::idx;
use super::point_mass::PointMassTerms;
use crate::scalar::Real;
use crate::vehicle::{AeroTerms, CoeffFactors, Vehicle};
use nalgebra::{SMatrix, SVector};
use num_dual::{DualSVec64, jacobian};

/// Ẋ = F(X, U) for X = (r, θ, φ, V, γ, ψ, α, β, σ, ω_x, ω_y, ω_z) and U = (M_x, M_y, M_z)
/// (eqs. 1–2 with 8–9; the F of eqs. 21–22). Lift and drag use the state's α and `eta`.
#[inline]
pub fn six_dof_rhs<T: Real>(
    vehicle: &Vehicle,
    x: &[T; 12],
    u: &[T; 3],
    eta: &CoeffFactors,
) -> [T; 12] {
    SixDofTerms::new(vehicle, x).rhs(vehicle, x, u, eta)
}

/// What F of eq. 22 needs of the state besides the moments and factors: the sines and
/// cosines of the six angles, the density and eq. 12's speed exponentials. Computing them
/// once serves both eq. 1 and eq. 2, the dynamic pressure for the control moments, and (by
/// [`SixDofTerms::shifted`]) an integrator's later stages.
#[derive(Debug, Clone, Copy)]
pub struct SixDofTerms<T> {
    point_mass: PointMassTerms<T>,
    aero: AeroTerms<T>,
    flow: FlowAngleTrig<T>,
}

impl<T: Real> SixDofTerms<T> {
    /// The terms at the 12-state `x`.
    #[inline]
    pub fn new(vehicle: &Vehicle, x: &[T; 12]) -> Self {
        Self {
            point_mass: PointMassTerms::new(vehicle, &idx::point_mass(x)),
            aero: AeroTerms::new(vehicle, x[idx::R], x[idx::V]),
            flow: FlowAngleTrig::new(x[idx::ALPHA], x[idx::BETA], x[idx::SIGMA]),
        }
    }

    /// Dynamic pressure ½ρV², Pa.
    #[inline]
    pub fn dynamic_pressure_pa(&self) -> T {
        self.aero.dynamic_pressure_pa()
    }

    /// F(X, U) at the state `x` these terms belong to.
    #[inline]
    pub fn rhs(&self, vehicle: &Vehicle, x: &[T; 12], u: &[T; 3], eta: &CoeffFactors) -> [T; 12] {
        let att = idx::attitude(x);
        let (l, d) = self.aero.lift_drag(vehicle, x[idx::ALPHA], eta);
        let pm = &self.point_mass;
        let p = pm.rhs(vehicle, l, d, self.flow.sigma);
        let a = attitude_rhs_with_trig(
            vehicle,
            &att,
            &self.flow,
            pm.sin_cos_gamma,
            x[idx::V],
            pm.gravity_mps2(),
            l,
            u,
        );
        idx::join(&p, &a)
    }
}

impl SixDofTerms<f64> {
    /// The terms at `to`, a small step from `from` whose terms these are, by addition
    /// theorems instead of library calls; `None` when the step is too large for the series.
    #[inline]
    pub fn shifted(&self, vehicle: &Vehicle, from: &[f64; 12], to: &[f64; 12]) -> Option<Self> {
        let step = |i: usize| to[i] - from[i];
        Some(Self {
            point_mass: self.point_mass.shifted(
                vehicle,
                &idx::point_mass(from),
                &idx::point_mass(to),
            )?,
            aero: self.aero.shifted(vehicle, step(idx::R), to[idx::V])?,
            flow: self
                .flow
                .shifted([step(idx::ALPHA), step(idx::BETA), step(idx::SIGMA)])?,
        })
    }
}

/// Exact Jacobians A = ∂F/∂X (12×12) and B = ∂F/∂U (12×3) of eq. 22, by forward-mode dual
/// numbers, together with F itself.
pub fn six_dof_jacobian(
    vehicle: &Vehicle,
    x: &[f64; 12],
    u: &[f64; 3],
    eta: &CoeffFactors,
) -> (SVector<f64, 12>, SMatrix<f64, 12, 12>, SMatrix<f64, 12, 3>) {
    let z = SVector::<f64, 15>::from_fn(|i, _| if i < 12 { x[i] } else { u[i - 12] });
    let (f, j) = jacobian(
        |z: SVector<DualSVec64<15>, 15>| {
            let xd: [DualSVec64<15>; 12] = std::array::from_fn(|i| z[i]);
            let ud = [z[12], z[13], z[14]];
            SVector::<DualSVec64<15>, 12>::from(six_dof_rhs(vehicle, &xd, &ud, eta))
        },
        &z,
    );
    let a: SMatrix<f64, 12, 12> = j.fixed_view::<12, 12>(0, 0).into_owned();
    let b: SMatrix<f64, 12, 3> = j.fixed_view::<12, 3>(0, 12).into_owned();
    (f, a, b)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A mid-glide state (45 km, 5.2 km/s) with small flow angles and rates, and moments.
    pub(crate) fn sample_state() -> ([f64; 12], [f64; 3]) {
        (
            [
                6_378_137.0 + 45_000.0,
                0.3,
                0.2,
                5200.0,
                -0.01,
                1.2,
                0.25,
                0.01,
                -0.4,
                0.002,
                -0.001,
                0.003,
            ],
            [0.5, -1.0, 3.0],
        )
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let v = Vehicle::default();
        let eta = CoeffFactors {
            d0: 1.1,
            l0: 0.8,
            ..CoeffFactors::NOMINAL
        };
        let (x, u) = sample_state();
        let (f, a, b) = six_dof_jacobian(&v, &x, &u, &eta);
        let f0 = six_dof_rhs(&v, &x, &u, &eta);
        for i in 0..12 {
            assert!((f[i] - f0[i]).abs() <= 1e-15 * f0[i].abs().max(1.0));
        }
        for j in 0..15 {
            let scale = if j == 0 {
                10.0
            } else if j == 3 {
                1.0
            } else {
                1e-4
            };
            let h = scale * 1e-3;
            let (mut xp, mut up) = (x, u);
            let (mut xm, mut um) = (x, u);
            if j < 12 {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up[j - 12] += h;
                um[j - 12] -= h;
            }
            let fp = six_dof_rhs(&v, &xp, &up, &eta);
            let fm = six_dof_rhs(&v, &xm, &um, &eta);
            for i in 0..12 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let ex = if j < 12 { a[(i, j)] } else { b[(i, j - 12)] };
                let tol = 1e-6 * ex.abs().max(fd.abs()) + 1e-12;
                assert!(
                    (fd - ex).abs() <= tol,
                    "d F{i}/d z{j}: fd {fd} vs exact {ex}"
                );
            }
        }
    }

    /// Terms carried by the addition theorems give the right-hand side of terms computed
    /// afresh, to rounding; a step too large for the series is refused.
    #[test]
    fn shifted_terms_equal_fresh_ones() {
        let v = Vehicle::default();
        let eta = CoeffFactors::PAPER_ERRORS;
        let (x, u) = sample_state();
        let base = SixDofTerms::new(&v, &x);
        let step = [
            -30.0, 1e-5, 2e-5, -1.5, 3e-4, -2e-4, 4e-3, -1e-3, 1.5e-2, 0.0, 0.0, 0.0,
        ];
        let to: [f64; 12] = std::array::from_fn(|i| x[i] + step[i]);
        let shifted = base.shifted(&v, &x, &to).expect("a small step");
        let (fs, ff) = (
            shifted.rhs(&v, &to, &u, &eta),
            SixDofTerms::new(&v, &to).rhs(&v, &to, &u, &eta),
        );
        for i in 0..12 {
            assert!(
                (fs[i] - ff[i]).abs() <= 4e-15 * ff[i].abs().max(1e-6),
                "component {i}: {} vs {}",
                fs[i],
                ff[i]
            );
        }
        assert!(
            (shifted.dynamic_pressure_pa() / SixDofTerms::new(&v, &to).dynamic_pressure_pa() - 1.0)
                .abs()
                < 1e-15
        );
        let mut far = to;
        far[8] += 0.1;
        assert!(base.shifted(&v, &x, &far).is_none());
        far = to;
        far[0] -= 500.0;
        assert!(base.shifted(&v, &x, &far).is_none());
    }
}

//! The 12-state 6-DOF model with the three moments as inputs: the right-hand side F of
//! eqs. 21–22, shared by the truth simulation, the GPM transcription and the LQR linearization.

use super::attitude::attitude_rhs;
use super::point_mass::point_mass_rhs_with_forces;
use crate::scalar::Real;
use crate::vehicle::{CoeffFactors, Vehicle};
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
    let pm = [x[0], x[1], x[2], x[3], x[4], x[5]];
    let att = [x[6], x[7], x[8], x[9], x[10], x[11]];
    let (l, d) = vehicle.lift_drag(x[0], x[3], x[6], eta);
    let p = point_mass_rhs_with_forces(vehicle, &pm, l, d, x[8].sin_cos());
    let g = vehicle.earth.gravity(x[0]);
    let a = attitude_rhs(vehicle, &att, x[4], x[3], g, l, u);
    [
        p[0], p[1], p[2], p[3], p[4], p[5], a[0], a[1], a[2], a[3], a[4], a[5],
    ]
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
mod tests {
    use super::*;

    fn sample_state() -> ([f64; 12], [f64; 3]) {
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
}

//! The exact linearization A = ∂F/∂X, B = ∂F/∂U of eq. 22 (the LQR's eqs. 21–22), written out
//! by hand.
//!
//! Why by hand when [`super::six_dof_jacobian`] gives the same matrices by dual numbers: the
//! finite-horizon gain table linearizes the model twice a knot over the whole remaining
//! horizon after every replan (about 13 500 times in a campaign flight), and each dual
//! evaluation carries 15 derivatives through every operation, also through the many that
//! depend on one or two states only (the atmosphere on r, the coefficients on α and V). The
//! chain rule below takes about a tenth of the instructions. The dual-number Jacobian stays
//! as the independent reference the tests compare against.

use super::idx::{ALPHA, BETA, GAMMA, PHI, PSI, R, SIGMA, V, WX, WY, WZ};
use crate::vehicle::{CoeffFactors, Vehicle};
use nalgebra::SMatrix;

/// The state Jacobian A of eq. 22.
type A = SMatrix<f64, 12, 12>;

/// Lift or drag (N) with its partial derivatives in r, V and α.
#[derive(Debug, Clone, Copy)]
struct Force {
    value: f64,
    r: f64,
    v: f64,
    alpha: f64,
}

/// Eq. 3 and eq. 12's lift and drag at (r, V, α) with their partials: q·S·C with
/// ∂q/∂r = −q/h_s (exponential atmosphere), ∂q/∂V = 2q/V.
fn lift_drag_partials(
    vehicle: &Vehicle,
    r: f64,
    v: f64,
    alpha: f64,
    eta: &CoeffFactors,
) -> (Force, Force) {
    let a = &vehicle.aero;
    let rho = vehicle.atmosphere.density(r - vehicle.earth.radius_m);
    let qs = rho * v * v * (0.5 * vehicle.s_ref_m2);
    let inv_hs = 1.0 / vehicle.atmosphere.scale_height_m;
    let e_l = (v * a.cl3_s_per_m).exp();
    let e_d = (v * a.cd3_s_per_m).exp();
    let cl = a.cl_with(alpha, e_l, eta);
    let cd = a.cd_with(alpha, e_d, eta);
    let force = |c: f64, c_v: f64, c_alpha: f64| Force {
        value: qs * c,
        r: -qs * c * inv_hs,
        v: 2.0 * qs * c / v + qs * c_v,
        alpha: qs * c_alpha,
    };
    (
        force(
            cl,
            a.cl3_s_per_m * e_l * a.cl2 * eta.l2,
            a.cl1_per_rad * eta.l1,
        ),
        force(
            cd,
            a.cd3_s_per_m * e_d * a.cd2 * eta.d2,
            2.0 * alpha * a.cd1_per_rad2 * eta.d1,
        ),
    )
}

/// A (12×12) and B (12×3) of eq. 22 at (X, U) with factors `eta`, exact: the derivatives of
/// [`super::six_dof_rhs`] term by term (eq. 1 in its rotating-Earth form, eq. 2's flow-angle
/// kinematics and Euler's equations). Equal to [`super::six_dof_jacobian`]'s to rounding
/// (test below). B does not depend on the state: the moments enter Euler's equations only.
pub fn six_dof_linearization(
    vehicle: &Vehicle,
    x: &[f64; 12],
    eta: &CoeffFactors,
) -> (SMatrix<f64, 12, 12>, SMatrix<f64, 12, 3>) {
    let mut a = SMatrix::<f64, 12, 12>::zeros();
    let (lift, drag) = lift_drag_partials(vehicle, x[R], x[V], x[ALPHA], eta);
    let shared = Shared::at(vehicle, x);
    point_mass_rows(vehicle, x, &shared, &lift, &drag, &mut a);
    flow_angle_rows(x, &shared, &lift, &mut a);
    let (b, euler) = euler_rows(vehicle, x);
    for (i, row) in euler.iter().enumerate() {
        for (j, d) in row.iter().enumerate() {
            a[(WX + i, WX + j)] = *d;
        }
    }
    (a, b)
}

/// What both row groups take of the state: 1/m, gravity μ/r² and its slope −2g/r, 1/V, and
/// the sines and cosines of γ and σ.
#[derive(Clone, Copy)]
struct Shared {
    inv_m: f64,
    g: f64,
    g_r: f64,
    inv_v: f64,
    gamma: (f64, f64),
    sigma: (f64, f64),
}

impl Shared {
    fn at(vehicle: &Vehicle, x: &[f64; 12]) -> Self {
        let g = vehicle.earth.gravity(x[R]);
        Self {
            inv_m: 1.0 / vehicle.mass_kg,
            g,
            g_r: -2.0 * g / x[R],
            inv_v: 1.0 / x[V],
            gamma: x[GAMMA].sin_cos(),
            sigma: x[SIGMA].sin_cos(),
        }
    }
}

/// Rows 0…5 of A: eq. 1 (θ never appears on its right-hand side, nor do the attitude's β and
/// body rates).
fn point_mass_rows(
    vehicle: &Vehicle,
    x: &[f64; 12],
    shared: &Shared,
    lift: &Force,
    drag: &Force,
    a: &mut A,
) {
    let w = vehicle.earth.omega_rad_s;
    let Shared {
        inv_m,
        g,
        g_r,
        inv_v,
        gamma: (sg, cg),
        sigma: (ss, cs),
    } = *shared;
    let (r, v) = (x[R], x[V]);
    let (sf, cf) = x[PHI].sin_cos();
    let (sp, cp) = x[PSI].sin_cos();
    let (w2, w2r) = (w * w, r * w * w);
    let inv_r = 1.0 / r;
    let (cos2f, sincf) = (cf * cf - sf * sf, sf * cf);

    // ṙ = V sin γ
    a[(R, V)] = sg;
    a[(R, GAMMA)] = v * cg;

    // θ̇ = V cos γ sin ψ / (r cos φ)
    let th = v * cg * sp * inv_r / cf;
    a[(1, R)] = -th * inv_r;
    a[(1, PHI)] = th * sf / cf;
    a[(1, V)] = cg * sp * inv_r / cf;
    a[(1, GAMMA)] = -v * sg * sp * inv_r / cf;
    a[(1, PSI)] = v * cg * cp * inv_r / cf;

    // φ̇ = V cos γ cos ψ / r
    let ph = v * cg * cp * inv_r;
    a[(PHI, R)] = -ph * inv_r;
    a[(PHI, V)] = cg * cp * inv_r;
    a[(PHI, GAMMA)] = -v * sg * cp * inv_r;
    a[(PHI, PSI)] = -v * cg * sp * inv_r;

    // V̇ = −D/m − g sin γ + ω²r cos φ (sin γ cos φ − cos γ sin φ cos ψ)
    let t3 = sg * cf * cf - cg * sincf * cp;
    a[(V, R)] = -drag.r * inv_m - g_r * sg + w2 * t3;
    a[(V, PHI)] = w2r * (-2.0 * sg * sincf - cg * cp * cos2f);
    a[(V, V)] = -drag.v * inv_m;
    a[(V, GAMMA)] = -g * cg + w2r * (cg * cf * cf + sg * sincf * cp);
    a[(V, PSI)] = w2r * cg * sincf * sp;
    a[(V, ALPHA)] = -drag.alpha * inv_m;

    // γ̇ = [L cos σ / m + (V²/r − g) cos γ + 2ωV cos φ sin ψ
    //      + ω²r cos φ (cos γ cos φ + sin γ cos ψ sin φ)] / V
    let t4 = cg * cf * cf + sg * cp * sincf;
    let n4 = lift.value * cs * inv_m + (v * v * inv_r - g) * cg + 2.0 * w * v * cf * sp + w2r * t4;
    a[(GAMMA, R)] = (lift.r * cs * inv_m + (-v * v * inv_r * inv_r - g_r) * cg + w2 * t4) * inv_v;
    a[(GAMMA, PHI)] =
        (-2.0 * w * v * sf * sp + w2r * (-2.0 * cg * sincf + sg * cp * cos2f)) * inv_v;
    a[(GAMMA, V)] = (lift.v * cs * inv_m + 2.0 * v * inv_r * cg + 2.0 * w * cf * sp) * inv_v
        - n4 * inv_v * inv_v;
    a[(GAMMA, GAMMA)] =
        (-(v * v * inv_r - g) * sg + w2r * (-sg * cf * cf + cg * cp * sincf)) * inv_v;
    a[(GAMMA, PSI)] = (2.0 * w * v * cf * cp - w2r * sg * sp * sincf) * inv_v;
    a[(GAMMA, ALPHA)] = lift.alpha * cs * inv_m * inv_v;
    a[(GAMMA, SIGMA)] = -lift.value * ss * inv_m * inv_v;

    // ψ̇ = [L sin σ / (m cos γ) + V²/r cos γ sin ψ tan φ − 2ωV (tan γ cos ψ cos φ − sin φ)
    //      + ω²r sin φ cos φ sin ψ / cos γ] / V
    let (tg, tf) = (sg / cg, sf / cf);
    let lift_turn = ss * inv_m / cg;
    let bank = lift.value * lift_turn;
    let curv = v * v * inv_r * cg * sp * tf;
    let cor = -2.0 * w * v * (tg * cp * cf - sf);
    let cen = w2r * sincf * sp / cg;
    let n5 = bank + curv + cor + cen;
    a[(PSI, R)] = (lift.r * lift_turn - curv * inv_r + w2 * sincf * sp / cg) * inv_v;
    a[(PSI, PHI)] = (v * v * inv_r * cg * sp / (cf * cf)
        + 2.0 * w * v * (tg * cp * sf + cf)
        + w2r * cos2f * sp / cg)
        * inv_v;
    a[(PSI, V)] =
        (lift.v * lift_turn + 2.0 * curv * inv_v + cor * inv_v) * inv_v - n5 * inv_v * inv_v;
    a[(PSI, GAMMA)] =
        (bank * tg - v * v * inv_r * sg * sp * tf - 2.0 * w * v * cp * cf / (cg * cg) + cen * tg)
            * inv_v;
    a[(PSI, PSI)] =
        (v * v * inv_r * cg * cp * tf + 2.0 * w * v * tg * sp * cf + w2r * sincf * cp / cg) * inv_v;
    a[(PSI, ALPHA)] = lift.alpha * lift_turn * inv_v;
    a[(PSI, SIGMA)] = lift.value * cs * inv_m / cg * inv_v;
}

/// Rows 6…8 of A: eq. 2's flow-angle kinematics, driven by the body rates, lift and gravity.
fn flow_angle_rows(x: &[f64; 12], shared: &Shared, lift: &Force, a: &mut A) {
    let Shared {
        inv_m,
        g,
        g_r,
        inv_v,
        gamma: (sg, cg),
        sigma: (ss, cs),
    } = *shared;
    let (wx, wz) = (x[WX], x[WZ]);
    let (sa, ca) = x[ALPHA].sin_cos();
    let (sb, cb) = x[BETA].sin_cos();
    let (tb, tg) = (sb / cb, sg / cg);
    let stab = wx * ca + wz * sa;
    let stab_alpha = -wx * sa + wz * ca;
    let lv = lift.value * inv_m * inv_v;

    // α̇ = ω_y − tan β (ω_x cos α + ω_z sin α) + (g cos γ cos σ / V − L/(mV)) / cos β
    let g6 = (g * cg * cs * inv_v - lv) / cb;
    a[(ALPHA, R)] = (g_r * cg * cs * inv_v - lift.r * inv_m * inv_v) / cb;
    a[(ALPHA, V)] = (-g * cg * cs * inv_v * inv_v - lift.v * inv_m * inv_v + lv * inv_v) / cb;
    a[(ALPHA, GAMMA)] = -g * sg * cs * inv_v / cb;
    a[(ALPHA, ALPHA)] = -tb * stab_alpha - lift.alpha * inv_m * inv_v / cb;
    a[(ALPHA, BETA)] = -stab / (cb * cb) + g6 * tb;
    a[(ALPHA, SIGMA)] = -g * cg * ss * inv_v / cb;
    a[(ALPHA, WX)] = -tb * ca;
    a[(ALPHA, WY)] = 1.0;
    a[(ALPHA, WZ)] = -tb * sa;

    // β̇ = ω_x sin α − ω_z cos α + g cos γ sin σ / V
    a[(BETA, R)] = g_r * cg * ss * inv_v;
    a[(BETA, V)] = -g * cg * ss * inv_v * inv_v;
    a[(BETA, GAMMA)] = -g * sg * ss * inv_v;
    a[(BETA, ALPHA)] = stab;
    a[(BETA, SIGMA)] = g * cg * cs * inv_v;
    a[(BETA, WX)] = sa;
    a[(BETA, WZ)] = -ca;

    // σ̇ = (ω_x cos α + ω_z sin α) / cos β − g cos γ cos σ tan β / V + L (tan γ sin σ + tan β)/(mV)
    let turn = tg * ss + tb;
    a[(SIGMA, R)] = -g_r * cg * cs * tb * inv_v + lift.r * turn * inv_m * inv_v;
    a[(SIGMA, V)] = g * cg * cs * tb * inv_v * inv_v + (lift.v * inv_m * inv_v - lv * inv_v) * turn;
    a[(SIGMA, GAMMA)] = g * sg * cs * tb * inv_v + lv * ss / (cg * cg);
    a[(SIGMA, ALPHA)] = stab_alpha / cb + lift.alpha * turn * inv_m * inv_v;
    a[(SIGMA, BETA)] = stab * tb / cb - g * cg * cs * inv_v / (cb * cb) + lv / (cb * cb);
    a[(SIGMA, SIGMA)] = g * cg * ss * tb * inv_v + lv * tg * cs;
    a[(SIGMA, WX)] = ca / cb;
    a[(SIGMA, WZ)] = sa / cb;
}

/// Euler's equations for principal inertias: B, and their 3×3 block of A in the body rates.
fn euler_rows(vehicle: &Vehicle, x: &[f64; 12]) -> (SMatrix<f64, 12, 3>, [[f64; 3]; 3]) {
    let [ixx, iyy, izz] = vehicle.inertia_kg_m2();
    let (wx, wy, wz) = (x[WX], x[WY], x[WZ]);
    let mut b = SMatrix::<f64, 12, 3>::zeros();
    b[(WX, 0)] = 1.0 / ixx;
    b[(WY, 1)] = 1.0 / iyy;
    b[(WZ, 2)] = 1.0 / izz;
    let (kx, ky, kz) = ((izz - iyy) / ixx, (ixx - izz) / iyy, (iyy - ixx) / izz);
    let rows = [
        [0.0, -wz * kx, -wy * kx],
        [-wz * ky, 0.0, -wx * ky],
        [-wy * kz, -wx * kz, 0.0],
    ];
    (b, rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::six_dof_jacobian;

    /// States across the flight's range: entry at 60 km and 6.4 km/s, mid-glide, terminal, and
    /// large flow angles and rates of either sign (a singular point of eq. 1 or 2 excepted).
    fn states() -> Vec<([f64; 12], [f64; 3])> {
        let r0 = 6_378_137.0;
        vec![
            (
                [
                    r0 + 60e3,
                    0.1,
                    0.2,
                    6400.0,
                    -0.01,
                    1.2,
                    0.26,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ],
                [0.0; 3],
            ),
            crate::dynamics::six_dof::tests::sample_state(),
            (
                [
                    r0 + 25e3,
                    -0.4,
                    0.7,
                    1800.0,
                    -0.2,
                    -2.5,
                    0.18,
                    -0.03,
                    1.1,
                    -0.05,
                    0.04,
                    -0.02,
                ],
                [-3.0, 10.0, -4.0],
            ),
            (
                [
                    r0 + 35e3,
                    1.0,
                    -0.9,
                    3000.0,
                    0.15,
                    3.0,
                    0.35,
                    0.05,
                    -1.3,
                    0.3,
                    -0.2,
                    0.25,
                ],
                [20.0, -5.0, 8.0],
            ),
        ]
    }

    /// The hand-written A and B equal the dual-number Jacobian of the same right-hand side (an
    /// independent formulation of every partial derivative) to a few ulps of each row's size.
    #[test]
    fn linearization_equals_the_dual_number_jacobian() {
        let v = Vehicle::default();
        for eta in [
            CoeffFactors::NOMINAL,
            CoeffFactors::PAPER_ERRORS,
            CoeffFactors {
                d0: 1.3,
                d1: 0.7,
                d2: 1.2,
                l0: 0.8,
                l1: 1.25,
                l2: 0.9,
            },
        ] {
            for (x, u) in states() {
                let (a, b) = six_dof_linearization(&v, &x, &eta);
                let (_, a_d, b_d) = six_dof_jacobian(&v, &x, &u, &eta);
                for i in 0..12 {
                    let scale = (0..12).map(|j| a_d[(i, j)].abs()).fold(0.0, f64::max);
                    for j in 0..12 {
                        assert!(
                            (a[(i, j)] - a_d[(i, j)]).abs() <= 4e-15 * scale,
                            "A[{i},{j}] = {} against {} at {x:?}",
                            a[(i, j)],
                            a_d[(i, j)]
                        );
                    }
                    for j in 0..3 {
                        assert_eq!(b[(i, j)], b_d[(i, j)], "B[{i},{j}]");
                    }
                }
            }
        }
    }
}

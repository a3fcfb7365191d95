//! Continuous algebraic Riccati equation (eq. 26): AᵀP + PA − PBR⁻¹BᵀP + Q = 0.
//!
//! Matrix sign function of the Hamiltonian (Newton iteration with determinant scaling), then
//! Newton–Kleinman refinement (docs/numerics.md). Written here: nalgebra has no CARE solver, and
//! the method is a few dozen lines on top of its LU and QR.

use nalgebra::DMatrix;

/// Why no stabilizing solution was returned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    /// Matrix shapes do not fit.
    #[error("dimension mismatch: {0}")]
    Dimensions(String),
    /// An entry of A, B, Q or R is NaN or infinite.
    #[error("{0} has a non-finite entry")]
    NonFinite(&'static str),
    /// R is not positive definite.
    #[error("R is not positive definite")]
    RNotPositiveDefinite,
    /// Q (its symmetric part) has a negative eigenvalue.
    #[error("Q is not positive semidefinite (smallest eigenvalue {0:e})")]
    QIndefinite(f64),
    /// The Hamiltonian has an eigenvalue on or next to the imaginary axis: a mode of A on the
    /// axis that the input cannot reach or Q cannot see (no stabilizing solution exists, or
    /// none that can be computed).
    #[error(
        "no stabilizing solution: the Hamiltonian has an eigenvalue next to the imaginary axis ({0})"
    )]
    ImaginaryAxis(String),
    /// (A, B) is not stabilizable: the solution found does not stabilize A − BR⁻¹BᵀP.
    #[error("no stabilizing solution: (A, B) not stabilizable or (A, Q) not detectable ({0})")]
    NotStabilizable(String),
    /// A stabilizing P was found but its residual is too large to trust.
    #[error("the solution's relative residual {0:e} exceeds {RESIDUAL_TOLERANCE:e}")]
    Inaccurate(f64),
}

impl RiccatiError {
    /// Whether the system itself has no stabilizing solution (a structural property: a
    /// shifted problem may then be posed), rather than bad data or lost accuracy.
    pub fn is_structural(&self) -> bool {
        matches!(
            self,
            RiccatiError::ImaginaryAxis(_) | RiccatiError::NotStabilizable(_)
        )
    }
}

/// Largest relative residual ([`care_residual`]) of a returned solution.
pub const RESIDUAL_TOLERANCE: f64 = 1e-8;

/// Relative change of the sign iteration below which it has converged.
const SIGN_TOLERANCE: f64 = 1e-13;

/// Below this relative change, an iteration that no longer halves the change has reached the
/// rounding floor (a small or badly conditioned R dithers at ~1e-12): it stops there and the
/// Newton–Kleinman steps and the residual check decide.
const SIGN_STAGNATION: f64 = 1e-9;

/// Newton–Kleinman steps after the sign function at most (each one solve of a Lyapunov
/// equation); from the sign function's P it needs 1–4.
const MAX_NEWTON_STEPS: usize = 12;

/// Below this relative step, a step that does not lower the residual ends the refinement.
const NEWTON_FLOOR: f64 = 1e-12;

/// The stabilizing solution P of AᵀP + PA − PBR⁻¹BᵀP + Q = 0 (eq. 26), symmetric, with
/// A − BR⁻¹BᵀP Hurwitz: the inputs checked, B whitened by R's Cholesky factor, the sign of
/// the Hamiltonian, P from its stable invariant subspace, Newton–Kleinman refinement, and
/// the closed loop and the residual checked.
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    check_inputs(a, b, q, r)?;
    let b_white = whitened(b, r)?;
    let g = &b_white * b_white.transpose(); // B R⁻¹ Bᵀ
    let qs = (q + q.transpose()) * 0.5;
    let sign = hamiltonian_sign(a, &g, &qs)?;
    let p = stable_subspace_solution(&sign)?;
    let p = newton_kleinman(a, &b_white, &g, &qs, p)?;
    // The solution must stabilize the closed loop.
    let acl = a - &g * &p;
    let max_re = acl
        .complex_eigenvalues()
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max);
    if max_re.is_nan() || max_re >= 0.0 {
        return Err(RiccatiError::NotStabilizable(format!(
            "closed loop has an eigenvalue with real part {max_re:e}"
        )));
    }
    let res = care_residual(a, b, q, r, &p);
    // NaN (a singular R cannot get here) fails too.
    if res.is_nan() || res > RESIDUAL_TOLERANCE {
        return Err(RiccatiError::Inaccurate(res));
    }
    Ok(p)
}

/// The shapes agree, every entry is finite, R is positive definite and Q positive
/// semidefinite (to rounding).
fn check_inputs(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(), RiccatiError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n || b.nrows() != n || q.shape() != (n, n) || r.shape() != (m, m) {
        return Err(RiccatiError::Dimensions(format!(
            "A {:?}, B {:?}, Q {:?}, R {:?}",
            a.shape(),
            b.shape(),
            q.shape(),
            r.shape()
        )));
    }
    for (name, m) in [("A", a), ("B", b), ("Q", q), ("R", r)] {
        if !m.iter().all(|v| v.is_finite()) {
            return Err(RiccatiError::NonFinite(name));
        }
    }
    if r.clone().cholesky().is_none() {
        return Err(RiccatiError::RNotPositiveDefinite);
    }
    let qs = (q + q.transpose()) * 0.5;
    let lo = qs
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    if lo < -1e-12 * qs.norm().max(1.0) {
        return Err(RiccatiError::QIndefinite(lo));
    }
    Ok(())
}

/// B̃ = BL⁻ᵀ with R = LLᵀ, so BR⁻¹Bᵀ = B̃B̃ᵀ: a triangular solve, never R⁻¹, and G
/// symmetric positive semidefinite by construction however badly conditioned R is.
fn whitened(b: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let r_chol = r
        .clone()
        .cholesky()
        .ok_or(RiccatiError::RNotPositiveDefinite)?;
    Ok(r_chol
        .l()
        .solve_lower_triangular(&b.transpose())
        .ok_or(RiccatiError::RNotPositiveDefinite)?
        .transpose())
}

/// The sign of the Hamiltonian H = [A, −G; −Q, −Aᵀ] by the determinant-scaled Newton
/// iteration Z ← (cZ + (cZ)⁻¹)/2.
fn hamiltonian_sign(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    qs: &DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    let n = a.nrows();
    let mut z = DMatrix::<f64>::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-qs));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let hamiltonian = z.clone();
    let axis = |why: &str| {
        // The nearest eigenvalue to the axis, relative to ‖H‖, says why.
        let h_norm = hamiltonian.norm().max(f64::MIN_POSITIVE);
        let near = hamiltonian
            .complex_eigenvalues()
            .iter()
            .map(|l| l.re.abs() / h_norm)
            .fold(f64::INFINITY, f64::min);
        RiccatiError::ImaginaryAxis(format!(
            "{why}; the nearest eigenvalue has |Re λ| = {near:.1e} ‖H‖"
        ))
    };
    let mut last_change = f64::INFINITY;
    for _ in 0..100 {
        let lu = z.clone().lu();
        let det = lu.determinant();
        let inv = lu
            .try_inverse()
            .ok_or_else(|| axis("singular Hamiltonian iterate"))?;
        let c = if det.is_finite() && det != 0.0 {
            det.abs().powf(-1.0 / (2.0 * n as f64))
        } else {
            1.0
        };
        let next = (&z * c + inv / c) * 0.5;
        let change = (&next - &z).norm() / next.norm();
        z = next;
        if !change.is_finite() {
            break;
        }
        if change < SIGN_TOLERANCE || (change < SIGN_STAGNATION && change > 0.5 * last_change) {
            return Ok(z);
        }
        last_change = change;
    }
    Err(axis("the Hamiltonian's sign iteration did not converge"))
}

/// P from the sign W of the Hamiltonian: (W + I)[I; P] = 0, i.e. [W12; W22 + I] P =
/// −[W11 + I; W21], solved in least squares and symmetrized.
fn stable_subspace_solution(w: &DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let n = w.nrows() / 2;
    let w11 = w.view((0, 0), (n, n)).into_owned();
    let w12 = w.view((0, n), (n, n)).into_owned();
    let w21 = w.view((n, 0), (n, n)).into_owned();
    let w22 = w.view((n, n), (n, n)).into_owned();
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w12);
    lhs.view_mut((n, 0), (n, n)).copy_from(&(&w22 + &eye));
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(&w11 + &eye)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-&w21));
    let p = lhs
        .svd(true, true)
        .solve(&rhs, 1e-14)
        .map_err(|e| RiccatiError::NotStabilizable(e.to_string()))?;
    Ok((&p + p.transpose()) * 0.5)
}

/// Newton–Kleinman in correction form from `p`: (A − GP)ᵀΔ + Δ(A − GP) = −Res(P), P ← P + Δ.
/// Solving for the correction rather than for P afresh keeps the residual's own rounding
/// out of the step; the sign function's P is a few digits short when R is badly
/// conditioned (cond(R) 1e10 leaves a residual ~1e-3), and Newton recovers them in a few
/// steps. The iterate with the smallest residual is kept: near the rounding floor a step
/// can make it worse.
fn newton_kleinman(
    a: &DMatrix<f64>,
    b_white: &DMatrix<f64>,
    g: &DMatrix<f64>,
    qs: &DMatrix<f64>,
    mut p: DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    let residual_of = |p: &DMatrix<f64>| {
        let pb = p * b_white;
        a.transpose() * p + p * a - &pb * pb.transpose() + qs
    };
    let mut res = residual_of(&p);
    let mut best = (res.norm(), p.clone());
    for _ in 0..MAX_NEWTON_STEPS {
        let acl = a - g * &p;
        let delta = lyapunov(&acl, &(-&res))?;
        let change = delta.norm() / p.norm().max(f64::MIN_POSITIVE);
        p += delta;
        p = (&p + p.transpose()) * 0.5;
        res = residual_of(&p);
        let norm = res.norm();
        if !norm.is_finite() {
            break;
        }
        if norm < best.0 {
            best = (norm, p.clone());
        } else if change < NEWTON_FLOOR {
            break;
        }
        if change < f64::EPSILON {
            break;
        }
    }
    Ok(best.1)
}

/// Solve AᵀX + XA = C for symmetric X by Bartels–Stewart on the complex Schur form
/// A = U T Uᴴ: with Y = UᴴXU and F = UᴴCU the equation is TᴴY + YT = F, which T's
/// triangularity solves element by element (column by column, each from the top). Unlike the
/// n²×n² Kronecker form it keeps its accuracy when A has nearly cancelling eigenvalues
/// (a weakly controllable mode).
fn lyapunov(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    use nalgebra::Complex;
    let n = a.nrows();
    let (u, t) = a.map(|v| Complex::new(v, 0.0)).schur().unpack();
    let f = u.adjoint() * c.map(|v| Complex::new(v, 0.0)) * &u;
    let mut y = DMatrix::<Complex<f64>>::zeros(n, n);
    let scale = t.norm().max(f64::MIN_POSITIVE);
    for j in 0..n {
        for i in 0..n {
            let mut s = f[(i, j)];
            for k in 0..i {
                s -= t[(k, i)].conj() * y[(k, j)];
            }
            for k in 0..j {
                s -= y[(i, k)] * t[(k, j)];
            }
            // conj(λ_i) + λ_j: zero only if A has eigenvalues symmetric about the axis.
            let d = t[(i, i)].conj() + t[(j, j)];
            if d.norm() <= 1e-14 * scale {
                return Err(RiccatiError::NotStabilizable(
                    "singular Lyapunov operator".into(),
                ));
            }
            y[(i, j)] = s / d;
        }
    }
    let x = (&u * y * u.adjoint()).map(|v| v.re);
    Ok((&x + x.transpose()) * 0.5)
}

/// Relative residual ‖AᵀP + PA − PBR⁻¹BᵀP + Q‖ / max(‖Q‖, ‖AᵀP + PA‖, ‖PBR⁻¹BᵀP‖)
/// (Frobenius); NaN when R is not positive definite.
pub fn care_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    // PBR⁻¹BᵀP = (PBL⁻ᵀ)(PBL⁻ᵀ)ᵀ with R = LLᵀ: no R⁻¹, whose rounding would dominate the
    // residual of a badly conditioned R.
    let Some(pb) = r
        .clone()
        .cholesky()
        .and_then(|c| c.l().solve_lower_triangular(&(b.transpose() * p)))
    else {
        return f64::NAN;
    };
    let lin = a.transpose() * p + p * a;
    let quad = pb.transpose() * &pb;
    let res = &lin - &quad + q;
    // Relative to the equation's largest term: a P that is large because R is small makes
    // the quadratic term, not Q, the scale.
    res.norm() / q.norm().max(lin.norm()).max(quad.norm())
}

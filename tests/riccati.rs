//! The Riccati solver of eq. 26 against closed forms, residuals on random stabilizable
//! systems, and a non-stabilizable system.

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use reentry::guidance::riccati::{RiccatiError, care_residual, solve_care};

#[test]
fn scalar_and_double_integrator_closed_forms() {
    // a = b = q = r = 1: p = a + √(a² + 1) = 1 + √2.
    let one = DMatrix::from_element(1, 1, 1.0);
    let p = solve_care(&one, &one, &one, &one).unwrap();
    assert!((p[(0, 0)] - (1.0 + 2f64.sqrt())).abs() < 1e-12);
    // Double integrator, Q = I, R = 1: P = [[√3, 1], [1, √3]].
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let p = solve_care(&a, &b, &DMatrix::identity(2, 2), &one).unwrap();
    let s3 = 3f64.sqrt();
    let expect = DMatrix::from_row_slice(2, 2, &[s3, 1.0, 1.0, s3]);
    assert!((p - expect).norm() < 1e-12);
}

#[test]
fn random_stabilizable_systems_meet_the_residual() {
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let mut worst: f64 = 0.0;
    for trial in 0..20 {
        let (n, m) = (12, 3);
        let mut rnd =
            |r: usize, c: usize| DMatrix::from_fn(r, c, |_, _| StandardNormal.sample(&mut rng));
        let a: DMatrix<f64> = rnd(n, n) * 0.5;
        let b: DMatrix<f64> = rnd(n, m);
        let c: DMatrix<f64> = rnd(n, n);
        let q = c.transpose() * &c * 0.1 + DMatrix::identity(n, n) * 1e-3;
        let rr: DMatrix<f64> = rnd(m, m);
        let r = &rr * rr.transpose() + DMatrix::identity(m, m);
        let p = solve_care(&a, &b, &q, &r).unwrap_or_else(|e| panic!("trial {trial}: {e}"));
        let res = care_residual(&a, &b, &q, &r, &p);
        assert!(res < 1e-9, "trial {trial}: residual {res:e}");
        worst = worst.max(res);
        assert!((&p - p.transpose()).norm() <= 1e-12 * p.norm());
        assert!(
            p.clone().cholesky().is_some(),
            "trial {trial}: P not positive definite"
        );
        let k = r.clone().try_inverse().unwrap() * b.transpose() * &p;
        let acl = &a - &b * k;
        assert!(
            acl.complex_eigenvalues().iter().all(|l| l.re < 0.0),
            "trial {trial}"
        );
    }
    eprintln!("20 random 12-state, 3-input systems: worst relative residual {worst:.2e}");
}

#[test]
fn a_non_stabilizable_system_is_an_error() {
    // The unstable mode x1 is not reachable from the input.
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let err = solve_care(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1)).unwrap_err();
    assert!(matches!(err, RiccatiError::NotStabilizable(_)), "{err}");
    eprintln!("non-stabilizable: {err}");
    // A non-positive-definite R is refused too.
    let err = solve_care(
        &a,
        &b,
        &DMatrix::identity(2, 2),
        &DMatrix::from_element(1, 1, -1.0),
    )
    .unwrap_err();
    assert_eq!(err, RiccatiError::RNotPositiveDefinite);
}

/// A random stabilizable 12-state, 3-input system (as in the residual test).
fn random_system(rng: &mut ChaCha8Rng) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let mut rnd = |r: usize, c: usize| DMatrix::from_fn(r, c, |_, _| StandardNormal.sample(rng));
    let a: DMatrix<f64> = rnd(12, 12) * 0.5;
    let b: DMatrix<f64> = rnd(12, 3);
    let c: DMatrix<f64> = rnd(12, 12);
    let q = c.transpose() * &c * 0.1 + DMatrix::identity(12, 12) * 1e-3;
    (a, b, q)
}

fn stabilizes(a: &DMatrix<f64>, b: &DMatrix<f64>, r: &DMatrix<f64>, p: &DMatrix<f64>) -> bool {
    let k = r.clone().try_inverse().unwrap() * b.transpose() * p;
    (a - b * k).complex_eigenvalues().iter().all(|l| l.re < 0.0)
}

#[test]
fn small_and_badly_conditioned_r_is_solved_not_called_unstabilizable() {
    // The sign iteration's change dithers at ~1e-12 here; a fixed 1e-13 rule never stopped
    // and the system was reported unstabilizable.
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    for (label, diag) in [
        ("R = 1e-6 I", [1e-6, 1e-6, 1e-6]),
        ("cond(R) = 1e7", [1.0, 1e-3, 1e-7]),
        ("cond(R) = 1e10", [1.0, 1e-5, 1e-10]),
    ] {
        for trial in 0..5 {
            let (a, b, q) = random_system(&mut rng);
            let r = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&diag));
            match solve_care(&a, &b, &q, &r) {
                Ok(p) => {
                    let res = care_residual(&a, &b, &q, &r, &p);
                    assert!(res <= 1e-8, "{label}, trial {trial}: residual {res:e}");
                    assert!(stabilizes(&a, &b, &r, &p), "{label}, trial {trial}");
                }
                // Every one of these is solved (none comes back `Inaccurate` either).
                Err(e) => panic!("{label}, trial {trial}: {e}"),
            }
        }
    }
}

#[test]
fn each_failure_has_its_own_error() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let (a, b, q) = random_system(&mut rng);
    let r = DMatrix::identity(3, 3);
    // Non-finite data.
    let mut bad = a.clone();
    bad[(3, 4)] = f64::NAN;
    assert_eq!(
        solve_care(&bad, &b, &q, &r).unwrap_err(),
        RiccatiError::NonFinite("A")
    );
    let mut bad_r = r.clone();
    bad_r[(0, 0)] = f64::INFINITY;
    assert_eq!(
        solve_care(&a, &b, &q, &bad_r).unwrap_err(),
        RiccatiError::NonFinite("R")
    );
    // An indefinite Q.
    let mut q_ind = q.clone();
    q_ind[(0, 0)] = -10.0;
    assert!(matches!(
        solve_care(&a, &b, &q_ind, &r).unwrap_err(),
        RiccatiError::QIndefinite(l) if l < 0.0
    ));
    // An undamped oscillator the input cannot reach and Q cannot see: the Hamiltonian has
    // eigenvalues ±i on the axis.
    let osc = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0]);
    let b3 = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
    let q3 = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&[0.0, 0.0, 1.0]));
    let e = solve_care(&osc, &b3, &q3, &DMatrix::identity(1, 1)).unwrap_err();
    assert!(matches!(e, RiccatiError::ImaginaryAxis(_)), "{e}");
    assert!(e.is_structural());
    assert!(!RiccatiError::Inaccurate(1e-3).is_structural());
}

/// Independent of `solve_care` (no sign function, no Schur form): AᵀX + XA = C in the n²×n²
/// Kronecker form, solved by LU.
fn kron_lyapunov(a: &DMatrix<f64>, c: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let at = a.transpose();
    let mut k = DMatrix::<f64>::zeros(n * n, n * n);
    for j in 0..n {
        for i in 0..n {
            for l in 0..n {
                k[(j * n + i, j * n + l)] += at[(i, l)];
                k[(j * n + i, l * n + i)] += at[(j, l)];
            }
        }
    }
    let x = k
        .lu()
        .solve(&DMatrix::from_column_slice(n * n, 1, c.as_slice()))
        .expect("a regular Lyapunov operator");
    let x = DMatrix::from_column_slice(n, n, x.as_slice());
    (&x + x.transpose()) * 0.5
}

/// The stabilizing CARE solution by another method: Newton–Kleinman from Bass's stabilizing
/// gain K₀ = BᵀZ⁻¹, (A + βI)Z + Z(A + βI)ᵀ = 2BBᵀ with β > max Re λ(A) (Kleinman 1968, Bass
/// 1961), iterated to a fixed point.
fn newton_kleinman(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> DMatrix<f64> {
    let n = a.nrows();
    // PBR⁻¹BᵀP = PB̃B̃ᵀP with B̃ = BL⁻ᵀ, R = LLᵀ: the same equation with R = I, whose
    // Newton steps do not carry R's conditioning.
    let l = r.clone().cholesky().expect("R positive definite").l();
    // Bass's gain stabilizes A − BK₀ whatever R is; it is computed from the given B (R's
    // scales would make Z as badly conditioned as R) and carried to B̃ as K̃₀ = LᵀK₀.
    let beta = a.norm() + 1.0;
    let shifted = (a + DMatrix::identity(n, n) * beta).transpose();
    let z = kron_lyapunov(&shifted, &(b * b.transpose() * 2.0));
    let k0 = b.transpose() * z.try_inverse().expect("(A, B) controllable");
    let mut k = l.transpose() * k0;
    let b = &(b * l.transpose().try_inverse().expect("L regular"));
    let r = &DMatrix::<f64>::identity(r.nrows(), r.nrows());
    let rinv = r.clone().try_inverse().unwrap();
    let mut p = DMatrix::<f64>::zeros(n, n);
    for _ in 0..60 {
        let acl = a - b * &k;
        let next = kron_lyapunov(&acl, &(-(q + k.transpose() * r * &k)));
        let change = (&next - &p).norm() / next.norm();
        p = next;
        k = &rinv * b.transpose() * &p;
        if change < 1e-15 {
            break;
        }
    }
    p
}

/// `solve_care` against Newton–Kleinman: agreement to `tol` (relative, Frobenius). Every
/// case below is solved, so an error (`Inaccurate` included) fails the test.
fn agrees(
    label: &str,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    tol: f64,
) -> f64 {
    let reference = newton_kleinman(a, b, q, r);
    match solve_care(a, b, q, r) {
        Ok(p) => {
            let rel = (&p - &reference).norm() / reference.norm();
            assert!(
                rel <= tol,
                "{label}: relative difference {rel:e}; residuals {:e} (solve_care), {:e} (Newton–Kleinman)",
                care_residual(a, b, q, r, &p),
                care_residual(a, b, q, r, &reference)
            );
            rel
        }
        Err(e) => panic!("{label}: {e}"),
    }
}

#[test]
fn care_agrees_with_newton_kleinman_from_bass_gain() {
    let mut rng = ChaCha8Rng::seed_from_u64(1961);
    let mut worst: f64 = 0.0;
    for trial in 0..20 {
        let (a, b, q) = random_system(&mut rng);
        let rr: DMatrix<f64> = DMatrix::from_fn(3, 3, |_, _| StandardNormal.sample(&mut rng));
        let r = &rr * rr.transpose() + DMatrix::identity(3, 3);
        worst = worst.max(agrees(&format!("random {trial}"), &a, &b, &q, &r, 1e-9));
    }
    eprintln!("20 random 12×3 systems: worst relative difference {worst:.1e}");
    // Badly conditioned R. (At cond(R) = 1e10 this reference itself fails: its Kronecker-form
    // Lyapunov solves lose the closed loop's fast modes, residual ~1. There
    // `care_agrees_with_scipy_refined_to_40_digits` compares against a 40-digit solution.)
    for (k, cond) in [1e4f64, 1e7].into_iter().enumerate() {
        let (a, b, q) = random_system(&mut rng);
        let r = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&[
            1.0,
            cond.sqrt().recip(),
            cond.recip(),
        ]));
        let d = agrees(&format!("cond(R) = {cond:e}"), &a, &b, &q, &r, 1e-7);
        eprintln!("cond(R) {cond:e} (case {k}): relative difference {d:.1e}");
    }
    // An unstable mode (λ = 0.5) the inputs reach only through a coupling ε.
    for eps in [1e-2, 1e-3, 1e-4] {
        let (mut a, mut b, q) = random_system(&mut rng);
        // Mode 0 is decoupled from the others' dynamics (row 0 of A), so its only way in is B.
        for j in 0..12 {
            a[(0, j)] = 0.0;
        }
        a[(0, 0)] = 0.5;
        for l in 0..3 {
            b[(0, l)] *= eps;
        }
        let r = DMatrix::identity(3, 3);
        let d = agrees(&format!("coupling {eps:e}"), &a, &b, &q, &r, 1e-7);
        eprintln!("input coupling {eps:e}: relative difference {d:.1e}");
    }
}

/// One case of tests/data/care_reference.json (written by tests/data/care_reference.py):
/// matrices row-major as f64 bit patterns, P the 40-digit solution rounded to f64.
#[derive(serde::Deserialize)]
struct Reference {
    label: String,
    n: usize,
    m: usize,
    a: Vec<u64>,
    b: Vec<u64>,
    q: Vec<u64>,
    r: Vec<u64>,
    p: Vec<u64>,
    scipy_relative_difference: f64,
}

fn from_bits(rows: usize, cols: usize, bits: &[u64]) -> DMatrix<f64> {
    assert_eq!(bits.len(), rows * cols);
    DMatrix::from_row_iterator(rows, cols, bits.iter().map(|&b| f64::from_bits(b)))
}

#[test]
fn care_agrees_with_scipy_refined_to_40_digits() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/care_reference.json"
    ))
    .expect("tests/data/care_reference.json");
    let cases: Vec<Reference> = serde_json::from_str(&text).expect("reference JSON");
    assert_eq!(cases.len(), 14);
    let mut worst_well: f64 = 0.0;
    let mut worst_hard: f64 = 0.0;
    for c in &cases {
        let (n, m) = (c.n, c.m);
        let a = from_bits(n, n, &c.a);
        let b = from_bits(n, m, &c.b);
        let q = from_bits(n, n, &c.q);
        let r = from_bits(m, m, &c.r);
        let reference = from_bits(n, n, &c.p);
        // The figures: 1e-9 on well-posed random systems, 1e-7 on cond(R) up to 1e10
        // and input coupling down to 1e-4.
        let hard = c.label.starts_with("cond") || c.label.starts_with("coupling");
        let tol = if hard { 1e-7 } else { 1e-9 };
        let p = solve_care(&a, &b, &q, &r).unwrap_or_else(|e| panic!("{}: {e}", c.label));
        let rel = (&p - &reference).norm() / reference.norm();
        eprintln!(
            "{:32} relative difference {rel:.1e} (scipy {:.1e}), residual {:.1e}",
            c.label,
            c.scipy_relative_difference,
            care_residual(&a, &b, &q, &r, &p)
        );
        assert!(
            rel <= tol,
            "{}: relative difference {rel:e} > {tol:e}",
            c.label
        );
        if hard {
            worst_hard = worst_hard.max(rel);
        } else {
            worst_well = worst_well.max(rel);
        }
    }
    eprintln!("worst: {worst_well:.1e} well posed, {worst_hard:.1e} hard");
}

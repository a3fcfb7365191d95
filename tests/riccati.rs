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
                // Lost accuracy is said as such, never as a structural failure.
                Err(RiccatiError::Inaccurate(res)) => {
                    eprintln!("{label}, trial {trial}: inaccurate ({res:e})")
                }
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

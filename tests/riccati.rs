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

//! Cost of the 12-state 6-DOF model: one RK4 step, and one exact Jacobian (eq. 22) by dual
//! numbers and by hand.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::SVector;
use reentry::dynamics::{rk4_step, six_dof_jacobian, six_dof_linearization, six_dof_rhs};
use reentry::vehicle::{CoeffFactors, Vehicle};
use std::hint::black_box;

fn state() -> ([f64; 12], [f64; 3]) {
    (
        [
            6_378_137.0 + 45_000.0,
            0.3,
            0.2,
            5200.0,
            -0.01,
            1.2,
            0.25,
            0.0,
            -0.4,
            0.002,
            -0.001,
            0.003,
        ],
        [0.5, -1.0, 3.0],
    )
}

fn bench(c: &mut Criterion) {
    let veh = Vehicle::default();
    let eta = CoeffFactors::NOMINAL;
    let (x, u) = state();
    let x = SVector::<f64, 12>::from(x);
    c.bench_function("rk4_step_12_state", |b| {
        let mut f = |_t: f64, x: &SVector<f64, 12>| {
            SVector::from(six_dof_rhs(&veh, &(*x).into(), &u, &eta))
        };
        b.iter(|| rk4_step(&mut f, 0.0, black_box(&x), black_box(0.01)))
    });
    let xa: [f64; 12] = x.into();
    c.bench_function("six_dof_jacobian", |b| {
        b.iter(|| six_dof_jacobian(&veh, black_box(&xa), black_box(&u), &eta))
    });
    // The same A and B by hand, as the LQR's gain tables take them.
    c.bench_function("six_dof_linearization", |b| {
        b.iter(|| six_dof_linearization(&veh, black_box(&xa), &eta))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! Cost of one coefficient-estimator period (UKF predict + update, 12 states, 4 measurements).

use criterion::{Criterion, criterion_group, criterion_main};
use reentry::dynamics::EntryState;
use reentry::estimation::{CoefficientEstimator, EstimatorSettings};
use reentry::vehicle::Vehicle;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let v = Vehicle::default();
    let x = EntryState::default().to_point_mass(&v);
    let z = [x[0], x[1], x[2], x[3]];
    let est = CoefficientEstimator::new(&v, &EstimatorSettings::default(), 0.0, &z, x[4], x[5]);
    c.bench_function("ukf_step_predict_update", |b| {
        b.iter_batched(
            || est.clone(),
            |mut e| {
                e.step(0.26, -0.5, Some(black_box(&z))).unwrap();
                e
            },
            criterion::BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);

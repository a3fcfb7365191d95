//! The coefficient estimator on the paper's coefficient-error case (section 4.3): truth
//! η_D0 = η_D1 = η_D2 = 1.1 (C_D +10 %) and η_L0 = 0.8 (C_L0 −20 %), the filter starting at
//! η = 1, navigation noise 10 m and 0.1 m/s at 10 Hz.

use reentry::estimation::experiment::{EstimateRecord, Experiment};

const NAMES: [&str; 6] = reentry::vehicle::CoeffFactors::NAMES;

fn at(rec: &[EstimateRecord], t: f64) -> &EstimateRecord {
    rec.iter()
        .find(|r| (r.t_s - t).abs() < 1e-6)
        .expect("sample")
}

fn worst_after(rec: &[EstimateRecord], t0: f64) -> (f64, f64) {
    rec.iter()
        .filter(|r| r.t_s >= t0)
        .fold((0.0f64, 0.0f64), |(a, b), r| {
            (a.max(r.cl_error_pct()), b.max(r.cd_error_pct()))
        })
}

#[test]
fn lift_and_drag_within_one_percent_after_70_s_and_paper_figures_at_100_s() {
    let exp = Experiment::paper_case(7);
    let truth = exp.truth_eta.to_array();
    let rec = exp.run();
    let (cl70, cd70) = worst_after(&rec, 70.0);
    let r100 = at(&rec, 100.0);
    eprintln!(
        "seed 7: worst after 70 s: C_L {cl70:.3} %, C_D {cd70:.3} %; at 100 s: C_L {:.3} %, C_D {:.3} %",
        r100.cl_error_pct(),
        r100.cd_error_pct()
    );
    assert!(
        cl70 < 1.0 && cd70 < 1.0,
        "C_L {cl70} %, C_D {cd70} % after 70 s"
    );
    assert!(
        r100.cl_error_pct() <= 0.86,
        "C_L error at 100 s {}",
        r100.cl_error_pct()
    );
    assert!(
        r100.cd_error_pct() <= 0.75,
        "C_D error at 100 s {}",
        r100.cd_error_pct()
    );
    // Every factor's error lies within three of the filter's own standard deviations: the
    // filter is consistent, and where it cannot separate a factor it says so.
    for t in [70.0, 100.0, 150.0] {
        let r = at(&rec, t);
        for i in 0..6 {
            let err = r.eta[i] - truth[i];
            eprintln!(
                "t {t:5.1} {}: {:.4} (truth {:.2}) ± {:.4}",
                NAMES[i], r.eta[i], truth[i], r.eta_std[i]
            );
            assert!(
                err.abs() <= 3.0 * r.eta_std[i],
                "t {t}: {} error {err} vs σ {}",
                NAMES[i],
                r.eta_std[i]
            );
        }
    }
    // The navigation solution the filter carries is good to the noise level.
    let last = rec.last().unwrap();
    assert!(last.position_error_m < 10.0 && last.speed_error_mps < 0.1);
}

#[test]
fn an_outlier_is_rejected_and_the_estimate_recovers() {
    let mut exp = Experiment::paper_case(7);
    exp.outliers_at_s = vec![50.0, 80.0];
    let rec = exp.run();
    let rejected: Vec<f64> = rec.iter().filter(|r| r.rejected).map(|r| r.t_s).collect();
    assert_eq!(rejected.len(), 2, "rejected at {rejected:?}");
    assert!(rec.iter().all(|r| r.eta.iter().all(|v| v.is_finite())));
    let (cl70, cd70) = worst_after(&rec, 70.0);
    assert!(
        cl70 < 1.0 && cd70 < 1.0,
        "C_L {cl70} %, C_D {cd70} % after 70 s"
    );
}

/// The spread over seeds (not in the default run: about 2 s per seed).
/// `cargo test --release --test ukf_coefficients -- --ignored --nocapture`
#[test]
#[ignore]
fn statistics_over_seeds() {
    let mut worst = Vec::new();
    let mut at100 = Vec::new();
    for seed in 1..=20 {
        let rec = Experiment::paper_case(seed).run();
        worst.push(worst_after(&rec, 70.0));
        let r = at(&rec, 100.0);
        at100.push((r.cl_error_pct(), r.cd_error_pct()));
    }
    let stats = |v: &[f64]| {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        (mean, v.iter().cloned().fold(0.0f64, f64::max))
    };
    let c = |f: fn(&(f64, f64)) -> f64, v: &[(f64, f64)]| v.iter().map(f).collect::<Vec<_>>();
    eprintln!(
        "20 seeds, worst error after 70 s: C_L mean/max {:?} %, C_D {:?} %",
        stats(&c(|p| p.0, &worst)),
        stats(&c(|p| p.1, &worst))
    );
    eprintln!(
        "20 seeds, error at 100 s: C_L mean/max {:?} %, C_D {:?} %",
        stats(&c(|p| p.0, &at100)),
        stats(&c(|p| p.1, &at100))
    );
    for (k, (w, a)) in worst.iter().zip(&at100).enumerate() {
        assert!(w.0 < 1.0 && w.1 < 1.0, "seed {}: {w:?}", k + 1);
        assert!(a.0 <= 0.86 && a.1 <= 0.75, "seed {}: {a:?}", k + 1);
    }
}

#[test]
fn a_near_singular_covariance_is_repaired_and_a_broken_one_reported() {
    use reentry::dynamics::EntryState;
    use reentry::estimation::{CoefficientEstimator, EstimatorSettings, UkfError};
    use reentry::vehicle::Vehicle;
    let v = Vehicle::default();
    let x = EntryState::default().to_point_mass(&v);
    let z = [x[0], x[1], x[2], x[3]];
    let mut est = CoefficientEstimator::new(&v, &EstimatorSettings::default(), 0.0, &z, x[4], x[5]);
    // η_D0 and η_D1 perfectly correlated: P is singular up to rounding.
    {
        let p = &mut est.filter_mut().p;
        let s = (p[(6, 6)] * p[(7, 7)]).sqrt();
        p[(6, 7)] = s;
        p[(7, 6)] = s;
        p[(7, 7)] = p[(6, 6)] * (1.0 - 1e-15);
    }
    for _ in 0..20 {
        est.step(0.26, -0.5, Some(&z)).expect("repaired");
    }
    assert!(
        est.filter()
            .x
            .iter()
            .chain(est.filter().p.iter())
            .all(|v| v.is_finite())
    );
    // A covariance with a negative variance is refused with a typed error; the state stays.
    let keep = est.filter().x;
    est.filter_mut().p[(8, 8)] = -1.0;
    let err = est.step(0.26, -0.5, Some(&z)).unwrap_err();
    assert!(matches!(err, UkfError::NotPositiveDefinite(_)), "{err}");
    assert_eq!(est.filter().x, keep);
}

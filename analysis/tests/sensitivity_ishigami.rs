//! The first-order sensitivity estimator against the Ishigami function's analytic indices
//! (a = 7, b = 0.1, 10 000 uniform samples on [−π, π]³): each within 0.03.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reentry_analysis::drivers::sensitivities;
use std::f64::consts::PI;

#[test]
fn ishigami_first_order_indices() {
    let (a, b) = (7.0, 0.1);
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let n = 10_000;
    let draw = |rng: &mut ChaCha8Rng| -> Vec<f64> {
        (0..n)
            .map(|_| -PI + 2.0 * PI * rng.random::<f64>())
            .collect()
    };
    let (x1, x2, x3) = (draw(&mut rng), draw(&mut rng), draw(&mut rng));
    let y: Vec<f64> = (0..n)
        .map(|i| x1[i].sin() + a * x2[i].sin().powi(2) + b * x3[i].powi(4) * x1[i].sin())
        .collect();
    // Analytic: V1 = ½(1 + bπ⁴/5)², V2 = a²/8, V3 = 0, V = V1 + V2 + b²π⁸/18 − b²π⁸/50.
    let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
    let v = v1 + v2 + v13;
    let expected = [("x1", v1 / v), ("x2", v2 / v), ("x3", 0.0)];
    let s = sensitivities(
        &[("y".into(), y)],
        &[("x1".into(), x1), ("x2".into(), x2), ("x3".into(), x3)],
    );
    for (q, want) in expected {
        let got = s.iter().find(|e| e.quantity == q).unwrap();
        println!(
            "{q}: {:.4} (analytic {want:.4}), 95 % [{:.4}, {:.4}], p {:.4}",
            got.index, got.interval.0, got.interval.1, got.p_value
        );
        assert!(
            (got.index - want).abs() < 0.03,
            "{q}: {} vs {want}",
            got.index
        );
        assert!(
            got.interval.0 <= want && want <= got.interval.1,
            "{q}: {:?}",
            got.interval
        );
        assert_eq!(got.significant, want > 0.0, "{q}");
    }
}

//! RK4 convergence order and event location on the point-mass model.

use nalgebra::SVector;
use reentry::dynamics::open_loop::{OpenLoopSettings, fly_constant_attitude};
use reentry::dynamics::{EntryState, point_mass_rhs, rk4_step};
use reentry::vehicle::{CoeffFactors, Vehicle};

fn fly(h: f64, t_end: f64) -> SVector<f64, 6> {
    let veh = Vehicle::default();
    let eta = CoeffFactors::NOMINAL;
    let mut x = SVector::from(EntryState::default().to_point_mass(&veh));
    let mut f = |_t: f64, x: &SVector<f64, 6>| {
        SVector::from(point_mass_rhs(&veh, &(*x).into(), 0.25, 0.5, &eta))
    };
    let n = (t_end / h).round() as usize;
    for k in 0..n {
        x = rk4_step(&mut f, k as f64 * h, &x, h);
    }
    x
}

/// Error in metres-equivalent: radius and arc length on the ground.
fn error(a: &SVector<f64, 6>, b: &SVector<f64, 6>) -> f64 {
    let r = a[0];
    ((a[0] - b[0]).powi(2) + (r * (a[1] - b[1])).powi(2) + (r * (a[2] - b[2])).powi(2)).sqrt()
}

#[test]
fn rk4_is_fourth_order_on_the_point_mass_model() {
    let t_end = 400.0;
    let reference = fly(0.01, t_end);
    let errs: Vec<f64> = [4.0, 2.0, 1.0]
        .iter()
        .map(|&h| error(&fly(h, t_end), &reference))
        .collect();
    eprintln!("RK4 errors at h = 4, 2, 1 s: {errs:?}");
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!((ratio - 16.0).abs() < 2.0, "errors {errs:?}, ratio {ratio}");
    }
}

#[test]
fn altitude_event_is_located_to_a_centimetre() {
    let veh = Vehicle::default();
    let settings = |dt_s| OpenLoopSettings {
        alpha_rad: 15f64.to_radians(),
        sigma_rad: 30f64.to_radians(),
        dt_s,
        final_altitude_m: 24_000.0,
        max_time_s: 5000.0,
    };
    let fine = fly_constant_attitude(
        &veh,
        &EntryState::default(),
        &CoeffFactors::NOMINAL,
        &settings(0.05),
    );
    let coarse = fly_constant_attitude(
        &veh,
        &EntryState::default(),
        &CoeffFactors::NOMINAL,
        &settings(0.1),
    );
    assert!(fine.reached_final_altitude && coarse.reached_final_altitude);
    for f in [&fine, &coarse] {
        assert!(
            (f.final_state.altitude_m - 24_000.0).abs() < 0.01,
            "{}",
            f.final_state.altitude_m
        );
    }
    // Both locate the same crossing: the time difference times the sink rate is below 1 cm.
    let sink =
        fine.final_state.speed_mps * fine.final_state.flight_path_deg.to_radians().sin().abs();
    let miss = (fine.time_s - coarse.time_s).abs() * sink;
    eprintln!(
        "event: fine t = {} s, coarse t = {} s, miss {miss:.2e} m",
        fine.time_s, coarse.time_s
    );
    assert!(
        miss < 0.01,
        "crossing differs by {miss} m ({} s)",
        fine.time_s - coarse.time_s
    );
}

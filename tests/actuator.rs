//! Second-order actuator: step response and limits.

use reentry::dynamics::SecondOrderActuator;
use reentry::vehicle::ActuatorParams;

fn simulate(act: &SecondOrderActuator, cmd: f64, dt: f64, t_end: f64) -> Vec<[f64; 2]> {
    let mut s = [0.0, 0.0];
    let mut out = vec![s];
    for _ in 0..(t_end / dt).round() as usize {
        s = act.step(s, cmd, dt);
        out.push(s);
    }
    out
}

#[test]
fn step_overshoot_matches_second_order_theory() {
    // Overshoot of an underdamped 2nd-order system: exp(−ζπ/√(1−ζ²)) = 4.32 % for ζ = 0.707.
    let act = SecondOrderActuator::from_params(&ActuatorParams::default());
    let zeta: f64 = 0.707;
    let theory = (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
    let cmd = 0.5f64.to_radians(); // small: the rate limit stays inactive
    let hist = simulate(&act, cmd, 1e-4, 1.0);
    let peak = hist.iter().map(|s| s[0]).fold(f64::MIN, f64::max);
    let overshoot = peak / cmd - 1.0;
    assert!((overshoot - 0.043).abs() <= 0.002, "overshoot {overshoot}");
    assert!(
        (overshoot - theory).abs() < 1e-4,
        "overshoot {overshoot} vs theory {theory}"
    );
    // Peak time π/(ω_n √(1−ζ²)).
    let wn = act.natural_frequency_rad_s;
    let tp_theory = std::f64::consts::PI / (wn * (1.0 - zeta * zeta).sqrt());
    let i_peak = hist.iter().position(|s| s[0] == peak).unwrap();
    assert!((i_peak as f64 * 1e-4 - tp_theory).abs() < 2e-4);
    // Settles on the command.
    assert!((hist.last().unwrap()[0] - cmd).abs() < 1e-9);
}

#[test]
fn rate_and_deflection_limits_hold() {
    let params = ActuatorParams::default();
    let act = SecondOrderActuator::from_params(&params);
    let dt = 1e-3;
    // A command beyond the stop: deflection saturates, and the rate limit binds on the way.
    let hist = simulate(&act, 40f64.to_radians(), dt, 1.0);
    let rate_max = params.deflection_rate_max_deg_s.to_radians();
    let mut max_rate: f64 = 0.0;
    for w in hist.windows(2) {
        let rate = (w[1][0] - w[0][0]) / dt;
        max_rate = max_rate.max(rate.abs());
        assert!(
            rate.abs() <= rate_max * (1.0 + 1e-9),
            "rate {rate} > {rate_max}"
        );
        assert!(w[1][0].abs() <= params.deflection_max_deg.to_radians() + 1e-15);
    }
    // The rate limit was actually reached (the unlimited response would be ~4× faster).
    assert!(max_rate > 0.99 * rate_max, "max rate {max_rate}");
    assert!((hist.last().unwrap()[0] - params.deflection_max_deg.to_radians()).abs() < 1e-12);
}

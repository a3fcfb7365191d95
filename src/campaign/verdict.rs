//! What makes a flown run a success: the campaign's `[success]` criteria applied to a flight's
//! outcome (terminal errors, the target miss, the path limits of eq. 5 with the excess a
//! campaign accepts, the flow-angle limits); docs/campaigns.md.

use super::definition::{Campaign, LimitMode};
use crate::simulation::FlightOutcome;

/// Why a completed run is not a success, if it is not.
pub(super) fn judge(c: &Campaign, o: &FlightOutcome) -> Option<String> {
    let s = &c.success;
    let t = &o.terminal;
    let mut why = Vec::new();
    if t.altitude_m.abs().is_nan() || t.altitude_m.abs() > s.max_altitude_error_m {
        why.push(format!("altitude error {:.1} m", t.altitude_m));
    }
    if t.position_m.is_nan() || t.position_m > s.max_position_error_m {
        why.push(format!("position error {:.1} m", t.position_m));
    }
    if t.speed_mps.abs().is_nan() || t.speed_mps.abs() > s.max_speed_error_mps {
        why.push(format!("speed error {:.3} m/s", t.speed_mps));
    }
    if c.flight.replan.enabled() {
        let miss = o.target_miss_m;
        if miss.is_nan() || miss > s.target_miss_tolerance_m() {
            why.push(format!("target miss {miss:.1} m"));
        }
    }
    let p = &o.path;
    if s.path_limits == LimitMode::Hard {
        let a = &s.accepted_excess;
        let excess = p.excess_pct(&c.vehicle.limits);
        for ((name, over_s), (excess, accepted)) in [
            ("heating", p.heat_rate_violation_s),
            ("dynamic pressure", p.dynamic_pressure_violation_s),
            ("load factor", p.load_factor_violation_s),
        ]
        .into_iter()
        .zip(excess.into_iter().zip([
            a.heat_rate_pct,
            a.dynamic_pressure_pct,
            a.load_factor_pct,
        ])) {
            if excess.is_nan() || excess > accepted {
                why.push(format!(
                    "{name} {excess:.2} % over its limit (for {over_s:.2} s)"
                ));
            }
        }
    }
    if s.flow_angle_limits == LimitMode::Hard {
        for (name, v) in [
            ("AOA", p.alpha_violation_s),
            ("sideslip", p.beta_violation_s),
            ("bank", p.bank_violation_s),
        ] {
            if v > 0.0 {
                why.push(format!("{name} outside its limits for {v:.2} s"));
            }
        }
    }
    (!why.is_empty()).then(|| why.join("; "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulation::FlightStatus;

    /// A completed flight on its reference's final point, with the given path maxima.
    fn flown(c: &Campaign, heat_w_m2: f64, pressure_pa: f64, load: f64) -> FlightOutcome {
        let mut o = FlightOutcome::new(&c.flight);
        o.status = FlightStatus::Completed;
        o.terminal = crate::simulation::TerminalErrors::between(&[0.0; 12], &[0.0; 12]);
        o.path.max_heat_rate_w_m2 = heat_w_m2;
        o.path.max_dynamic_pressure_pa = pressure_pa;
        o.path.max_load_factor = load;
        o
    }

    fn campaign() -> Campaign {
        Campaign::from_toml("c.toml", "name = \"c\"\nruns = 1\nseed = 1\n").expect("valid")
    }

    #[test]
    fn path_limits_are_hard_by_default_with_no_hidden_tolerance() {
        let c = campaign();
        assert_eq!(c.success.path_limits, LimitMode::Hard);
        let lim = c.vehicle.limits;
        let inside = flown(&c, lim.heat_rate_max_w_m2, lim.dynamic_pressure_max_pa, 2.9);
        assert_eq!(judge(&c, &inside), None);
        // One part in 10⁶ over the heating limit fails the run, and the reason says so.
        let over = flown(&c, lim.heat_rate_max_w_m2 * (1.0 + 1e-6), 1e4, 2.0);
        let why = judge(&c, &over).expect("a failure");
        assert!(why.starts_with("heating 0.00 % over its limit"), "{why}");
        let over = flown(&c, 1e6, lim.dynamic_pressure_max_pa * 1.03, 3.06);
        let why = judge(&c, &over).expect("a failure");
        assert!(
            why.contains("dynamic pressure 3.00 %") && why.contains("load factor 2.00 %"),
            "{why}"
        );
        // A run without path values (it never flew a step) is not inside the limits.
        assert!(judge(&c, &flown(&c, f64::NAN, 1e4, 2.0)).is_some());
    }

    #[test]
    fn an_accepted_excess_is_per_limit_and_soft_limits_only_record() {
        let mut c = campaign();
        c.success.accepted_excess.heat_rate_pct = 2.0;
        let lim = c.vehicle.limits;
        let heat = |f: f64| flown(&c, lim.heat_rate_max_w_m2 * f, 1e4, 2.0);
        assert_eq!(judge(&c, &heat(1.019)), None);
        assert!(judge(&c, &heat(1.021)).is_some());
        // The heating allowance does not carry over to the dynamic pressure.
        let q = flown(&c, 1e6, lim.dynamic_pressure_max_pa * 1.01, 2.0);
        assert!(judge(&c, &q).is_some_and(|w| w.starts_with("dynamic pressure")));
        c.success.path_limits = LimitMode::Soft;
        assert_eq!(judge(&c, &q), None);
    }

    #[test]
    fn accepted_excess_out_of_range_is_refused_naming_the_key() {
        for bad in ["-1.0", "101.0", "nan"] {
            let text = format!(
                "name = \"c\"\nruns = 1\nseed = 1\n[success.accepted_excess]\nheat_rate_pct = {bad}\n"
            );
            let e = Campaign::from_toml("c.toml", &text)
                .expect_err(bad)
                .to_string();
            assert!(e.contains("success.accepted_excess.heat_rate_pct"), "{e}");
            assert!(e.contains("line 5"), "{e}");
        }
    }
}

//! When a flight replans and when it switches to the new reference: the paper's scheduled
//! replan (section 4.4: a solve from the state at `start_s`, the switch at `switch_s`), the
//! event-driven replans (when the estimated coefficients no longer predict what the active
//! reference was planned with), and the pending switch (a solved reference waits for its
//! switch time and for the solve's own wall time). No solving here: the flight asks the
//! policy and poses the problem itself.

use crate::simulation::TICK_S;
use crate::simulation::config::{EnergyReserve, EventReplan, ScheduledReplan};
use crate::trajectory::Solution;
use crate::vehicle::{CoeffFactors, Vehicle};

/// A solved replan waiting for its switch.
pub(in crate::simulation) struct Pending {
    /// The new reference.
    pub(in crate::simulation) reference: Solution<12, 3>,
    /// The factors it was planned with.
    pub(in crate::simulation) eta: CoeffFactors,
    /// When the flight computer has the solution: the solve's start plus its iterations'
    /// time ([`ReplanSettings::iteration_s`](crate::simulation::ReplanSettings::iteration_s)), s.
    pub(in crate::simulation) available_s: f64,
    /// The switch time asked for, s.
    pub(in crate::simulation) switch_s: f64,
    /// Index of the replan's record.
    pub(in crate::simulation) record: usize,
}

impl Pending {
    /// Whether the flight may switch at `t`: the switch time has come and the solve is done.
    pub(in crate::simulation) fn ready(&self, t: f64) -> bool {
        switch_ready(t, self.switch_s, self.available_s)
    }
}

/// Whether a reference due at `switch_s` and available at `available_s` may be flown at `t`.
fn switch_ready(t: f64, switch_s: f64, available_s: f64) -> bool {
    t >= switch_s - TICK_S && t >= available_s - TICK_S
}

/// How far the navigation estimate is from the active reference at one instant (estimate −
/// reference).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackingError {
    /// Altitude error, m.
    pub altitude_m: f64,
    /// Speed error, m/s.
    pub speed_mps: f64,
}

/// The replan triggers' state over a flight.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplanPolicy {
    scheduled_done: bool,
    released: bool,
    next_check_s: f64,
    event_replans: usize,
    last_replan_s: f64,
}

impl Default for ReplanPolicy {
    fn default() -> Self {
        Self {
            scheduled_done: false,
            released: false,
            next_check_s: f64::NEG_INFINITY,
            event_replans: 0,
            last_replan_s: f64::NEG_INFINITY,
        }
    }
}

impl ReplanPolicy {
    /// The scheduled replan, once, at the first tick from its start time: its switch time.
    pub fn scheduled(&mut self, t: f64, s: Option<&ScheduledReplan>) -> Option<f64> {
        let s = s?;
        if self.scheduled_done || t < s.start_s - TICK_S {
            return None;
        }
        self.scheduled_done = true;
        self.last_replan_s = t;
        Some(s.switch_s)
    }

    /// The energy reserve's release replan, once, at the first tick below its speed after
    /// the scheduled replan (when there is one): its switch time.
    pub fn release(
        &mut self,
        t: f64,
        speed_mps: f64,
        r: Option<&EnergyReserve>,
        scheduled: Option<&ScheduledReplan>,
        window_s: f64,
    ) -> Option<f64> {
        let r = r?;
        let after_scheduled = scheduled.is_none() || self.scheduled_done;
        if self.released || !after_scheduled || speed_mps >= r.release_below_mps {
            return None;
        }
        self.released = true;
        self.last_replan_s = t;
        Some(t + window_s)
    }

    /// Whether the reserve is released.
    pub fn reserve_released(&self) -> bool {
        self.released
    }

    /// Whether an event check is due at `t` (no replan pending, from `earliest_s`, every
    /// `check_interval_s`); a due check books the next one.
    pub fn event_check_due(&mut self, t: f64, e: &EventReplan, pending: bool) -> bool {
        if pending || t < e.earliest_s - TICK_S || t < self.next_check_s - TICK_S {
            return false;
        }
        self.next_check_s = t + e.check_interval_s;
        true
    }

    /// After a check measured `drift` and the tracking error `off` with `remaining_s` left on
    /// the active reference: whether to replan now (at most `max_replans`, `min_interval_s`
    /// apart, not with less than `min_remaining_s` left, only with the drift above
    /// `threshold` or a tracking error beyond its bound), and if so its switch time.
    pub fn event_fires(
        &mut self,
        t: f64,
        e: &EventReplan,
        remaining_s: f64,
        drift: f64,
        off: TrackingError,
    ) -> Option<f64> {
        let fires = self.event_replans < e.max_replans
            && t - self.last_replan_s >= e.min_interval_s - TICK_S
            && remaining_s >= e.min_remaining_s
            && (drift > e.threshold
                || off.altitude_m.abs() > e.altitude_error_m
                || off.speed_mps.abs() > e.speed_error_mps);
        if !fires {
            return None;
        }
        self.event_replans += 1;
        self.last_replan_s = t;
        Some(t + e.window_s)
    }
}

/// Samples of the remaining reference the drift (and a cautious replan's lift-to-drag ratio)
/// is evaluated on.
const DRIFT_SAMPLES: usize = 24;

/// (α, V), rad and m/s, of `reference` at `DRIFT_SAMPLES + 1` evenly spaced times from `t` to
/// its end: the flow conditions the rest of the flight will see.
pub(in crate::simulation) fn remaining_flow(
    reference: &Solution<12, 3>,
    t: f64,
) -> [(f64, f64); DRIFT_SAMPLES + 1] {
    use crate::dynamics::idx;
    std::array::from_fn(|k| {
        let x = reference.state_at(t + (reference.tf_s - t) * k as f64 / DRIFT_SAMPLES as f64);
        (x[idx::ALPHA], x[idx::V])
    })
}

/// Largest relative change of C_L or C_D along the rest of `reference` (from `t`) between the
/// factors it was planned with and the estimates, counting only factors that moved by more
/// than `significance` standard deviations.
pub(in crate::simulation) fn coefficient_drift(
    v: &Vehicle,
    reference: &Solution<12, 3>,
    t: f64,
    planned: &CoeffFactors,
    estimate: &CoeffFactors,
    estimate_std: &[f64; 6],
    significance: f64,
) -> f64 {
    let p = planned.to_array();
    let e = estimate.to_array();
    let moved = CoeffFactors::from_array(std::array::from_fn(|i| {
        if (e[i] - p[i]).abs() > significance * estimate_std[i] {
            e[i]
        } else {
            p[i]
        }
    }));
    remaining_flow(reference, t)
        .into_iter()
        .map(|(alpha, speed)| {
            let (cla, cda) = (
                v.aero.cl(alpha, speed, planned),
                v.aero.cd(alpha, speed, planned),
            );
            let (clb, cdb) = (
                v.aero.cl(alpha, speed, &moved),
                v.aero.cd(alpha, speed, &moved),
            );
            ((clb - cla) / cla).abs().max(((cdb - cda) / cda).abs())
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ticks of a 10 Hz guidance loop from `t0` to `t1`, as the flight computes them (from
    /// the step count).
    fn ticks(t0: f64, t1: f64) -> impl Iterator<Item = f64> {
        (0..)
            .map(move |k| t0 + k as f64 * 0.1)
            .take_while(move |t| *t <= t1)
    }

    #[test]
    fn the_scheduled_replan_fires_once_at_its_start() {
        let s = ScheduledReplan {
            start_s: 120.0,
            switch_s: 125.0,
        };
        let mut p = ReplanPolicy::default();
        let fired: Vec<(f64, f64)> = ticks(0.0, 400.0)
            .filter_map(|t| p.scheduled(t, Some(&s)).map(|sw| (t, sw)))
            .collect();
        assert_eq!(fired.len(), 1);
        // 120 s is reached by 1200 steps of 0.1 s within rounding: the tick tolerance takes it.
        assert!((fired[0].0 - 120.0).abs() < 1e-9, "{fired:?}");
        assert_eq!(fired[0].1, 125.0);
        assert_eq!(ReplanPolicy::default().scheduled(500.0, None), None);
    }

    #[test]
    fn the_reserve_is_released_once_below_its_speed_after_the_scheduled_replan() {
        let r = EnergyReserve {
            caution_sigma: 0.0,
            speed_mps: 40.0,
            release_below_mps: 2500.0,
        };
        let s = ScheduledReplan {
            start_s: 120.0,
            switch_s: 130.0,
        };
        // Speed falls 3 m/s a tick from 6400 m/s: below 2500 m/s from tick 1301 on.
        let speed = |k: usize| 6400.0 - 3.0 * k as f64;
        let mut p = ReplanPolicy::default();
        assert!(!p.reserve_released());
        let mut fired = Vec::new();
        for (k, t) in ticks(0.0, 400.0).enumerate() {
            p.scheduled(t, Some(&s));
            if let Some(sw) = p.release(t, speed(k), Some(&r), Some(&s), 10.0) {
                fired.push((k, sw - t));
            }
        }
        assert_eq!(fired.len(), 1, "{fired:?}");
        assert_eq!(fired[0].0, 1301);
        assert!((fired[0].1 - 10.0).abs() < 1e-9);
        assert!(p.reserve_released());
        // Below the speed before the scheduled replan: it waits for it.
        let mut q = ReplanPolicy::default();
        assert_eq!(q.release(50.0, 2000.0, Some(&r), Some(&s), 10.0), None);
        assert!(q.scheduled(120.0, Some(&s)).is_some());
        assert_eq!(
            q.release(120.1, 2000.0, Some(&r), Some(&s), 10.0),
            Some(130.1)
        );
        // No reserve, no release.
        let mut n = ReplanPolicy::default();
        assert_eq!(n.release(500.0, 1000.0, None, None, 10.0), None);
        assert!(!n.reserve_released());
    }

    /// The shipped event policy: drift threshold 1 %, checks every 10 s from 150 s, replans at
    /// least 100 s apart and 200 s before the end, a 10 s solve window, at most 3.
    fn event() -> EventReplan {
        EventReplan::default()
    }

    /// Event replans over a flight ending at `tf`, with `drift(t)` measured at each check:
    /// the checks made and the replans fired, as (time, switch time).
    fn flight(
        tf: f64,
        drift: impl Fn(f64) -> f64,
        after_scheduled: Option<f64>,
    ) -> (Vec<f64>, Vec<(f64, f64)>) {
        let e = event();
        let mut p = ReplanPolicy::default();
        if let Some(t) = after_scheduled {
            let s = ScheduledReplan {
                start_s: t,
                switch_s: t + 5.0,
            };
            p.scheduled(t, Some(&s)).unwrap();
        }
        let (mut checks, mut fired) = (Vec::new(), Vec::new());
        for t in (0..=(tf as usize)).map(|s| s as f64) {
            if p.event_check_due(t, &e, false) {
                checks.push(t);
                if let Some(sw) = p.event_fires(t, &e, tf - t, drift(t), TrackingError::default()) {
                    fired.push((t, sw));
                }
            }
        }
        (checks, fired)
    }

    #[test]
    fn event_checks_start_late_and_keep_their_interval() {
        let (checks, fired) = flight(400.0, |_| 0.0, None);
        assert_eq!(checks.first(), Some(&150.0));
        assert!(checks.windows(2).all(|w| w[1] - w[0] == 10.0));
        assert!(fired.is_empty(), "no drift, no replan");
    }

    #[test]
    fn event_replans_are_spaced_counted_and_stop_near_the_end() {
        // Drift above the threshold throughout: replans at 150, 250, 350 s (min interval 100 s),
        // and no fourth (max_replans 3) although 450 s still has 550 s left.
        let (_, fired) = flight(1000.0, |_| 0.02, None);
        assert_eq!(fired, [(150.0, 160.0), (250.0, 260.0), (350.0, 360.0)]);
        // Only 200 s of reference must be left: on a 500 s flight nothing after 300 s.
        let (_, fired) = flight(500.0, |_| 0.02, None);
        assert_eq!(fired, [(150.0, 160.0), (250.0, 260.0)]);
        // A drift at the threshold is not above it.
        let (_, fired) = flight(1000.0, |_| 0.01, None);
        assert!(fired.is_empty());
        // The scheduled replan counts for the spacing (not for the count).
        let (_, fired) = flight(1000.0, |_| 0.02, Some(120.0));
        assert_eq!(fired, [(220.0, 230.0), (320.0, 330.0), (420.0, 430.0)]);
    }

    #[test]
    fn an_altitude_error_beyond_its_bound_fires_without_drift() {
        let e = EventReplan {
            altitude_error_m: 1500.0,
            ..event()
        };
        let mut p = ReplanPolicy::default();
        // 1.4 km below the reference: not yet; 1.6 km below or above: a replan.
        assert_eq!(p.event_fires(300.0, &e, 1000.0, 0.0, alt(-1400.0)), None);
        assert_eq!(
            p.event_fires(310.0, &e, 1000.0, 0.0, alt(-1600.0)),
            Some(320.0)
        );
        // Spaced like every event replan.
        assert_eq!(p.event_fires(350.0, &e, 1000.0, 0.0, alt(1600.0)), None);
        assert_eq!(
            p.event_fires(410.0, &e, 1000.0, 0.0, alt(1600.0)),
            Some(420.0)
        );
        // Off by default.
        let mut p = ReplanPolicy::default();
        assert_eq!(
            p.event_fires(300.0, &event(), 1000.0, 0.0, alt(-9000.0)),
            None
        );
    }

    fn alt(altitude_m: f64) -> TrackingError {
        TrackingError {
            altitude_m,
            speed_mps: 0.0,
        }
    }

    #[test]
    fn a_speed_error_beyond_its_bound_fires_without_drift() {
        let e = EventReplan {
            speed_error_mps: 30.0,
            ..event()
        };
        let slow = |speed_mps| TrackingError {
            altitude_m: 0.0,
            speed_mps,
        };
        let mut p = ReplanPolicy::default();
        assert_eq!(p.event_fires(300.0, &e, 1000.0, 0.0, slow(-29.0)), None);
        assert_eq!(
            p.event_fires(310.0, &e, 1000.0, 0.0, slow(-31.0)),
            Some(320.0)
        );
        let mut p = ReplanPolicy::default();
        assert_eq!(
            p.event_fires(300.0, &e, 1000.0, 0.0, slow(31.0)),
            Some(310.0)
        );
        // Off by default.
        let mut p = ReplanPolicy::default();
        assert_eq!(
            p.event_fires(300.0, &event(), 1000.0, 0.0, slow(-500.0)),
            None
        );
    }

    #[test]
    fn no_check_while_a_replan_is_pending() {
        let e = event();
        let mut p = ReplanPolicy::default();
        assert!(!p.event_check_due(200.0, &e, true));
        // The pending replan did not book the next check.
        assert!(p.event_check_due(200.0, &e, false));
        assert!(!p.event_check_due(205.0, &e, false));
        assert!(p.event_check_due(210.0, &e, false));
    }

    #[test]
    fn a_pending_switch_waits_for_its_time_and_for_the_solve() {
        // Solved at 121.3 s for a switch at 125 s.
        assert!(!switch_ready(124.9, 125.0, 121.3));
        assert!(switch_ready(125.0 - 1e-12, 125.0, 121.3));
        // A solve that took longer than the window: the switch waits for it.
        assert!(!switch_ready(127.0, 125.0, 127.4));
        assert!(switch_ready(127.4, 125.0, 127.4));
    }
}

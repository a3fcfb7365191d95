//! The guidance step of the loop, at the guidance rate: the replans the policy asks for, the
//! switch to a pending reference when it is ready, and LQR tracking of the active one within
//! the path guard's bounds (eqs. 19–26).

use super::{Active, Estimates, FlightState, Loop};
use crate::dynamics::idx;
use crate::guidance::{state_error, yield_to_guard};
use crate::simulation::TICK_S;
use crate::simulation::gains::gains_for;
use crate::simulation::limits::CommandLimits;
use crate::simulation::outcome::{FlightStatus, ReplanPath};
use crate::simulation::replanning::policy::{Pending, TrackingError, coefficient_drift};
use crate::simulation::replanning::{Asked, replan};
use crate::vehicle::CoeffFactors;
use nalgebra::SVector;

impl Loop<'_> {
    /// Guidance at its rate: replanning (the policy's triggers, then a pending switch), then
    /// LQR (eqs. 19–26), M_g = M_ref + ΔU, ΔU = −K ΔX. Some(status) ends the flight.
    pub(super) fn guide(
        &self,
        f: &mut FlightState,
        est: &Estimates,
        lim: &CommandLimits,
    ) -> Option<FlightStatus> {
        let x_hat: [f64; 12] =
            std::array::from_fn(|i| if i < 6 { est.nav[i] } else { f.att_meas[i - 6] });
        self.ask_replans(f, est, &x_hat);
        if let Some(done) = self.switch_when_ready(f, est) {
            return Some(done);
        }
        self.track(f, est, &x_hat, lim)
    }

    /// The replans the policy asks for now, from the estimated state `x_hat`: the scheduled
    /// one, the energy reserve's release, and the event replans (coefficient drift, or the
    /// flight off its reference). Each replaces any pending one.
    fn ask_replans(&self, f: &mut FlightState, est: &Estimates, x_hat: &[f64; 12]) {
        let (cfg, v) = (self.cfg, self.v);
        let t = f.t;
        let ask = |f: &mut FlightState, switch_s: f64| {
            f.pending = replan(
                cfg,
                t,
                x_hat,
                &est.eta_hat,
                &f.ukf.factor_covariance(),
                &f.active.reference,
                Asked {
                    switch_s,
                    reserve_released: f.policy.reserve_released(),
                    active_drop_m: f.active.record.map_or(0.0, |i| f.replans[i].aim_drop_m),
                },
                &mut f.replans,
            );
        };
        if let Some(switch_s) = f.policy.scheduled(t, cfg.replan.scheduled.as_ref()) {
            ask(f, switch_s);
        }
        // The release replan switches after the event replans' window (their default when
        // the flight has none).
        let window_s = cfg.replan.event.unwrap_or_default().window_s;
        if let Some(switch_s) = f.policy.release(
            t,
            est.nav[idx::V],
            cfg.replan.energy_reserve.as_ref(),
            cfg.replan.scheduled.as_ref(),
            window_s,
        ) {
            ask(f, switch_s);
        }
        if let Some(e) = cfg.replan.event
            && f.policy.event_check_due(t, &e, f.pending.is_some())
        {
            let drift = coefficient_drift(
                &v,
                &f.active.reference,
                t,
                &f.active.eta,
                &est.eta_hat,
                &f.ukf.factor_std(),
                e.significance,
            );
            let remaining_s = f.active.reference.tf_s - t;
            let x_ref = f.active.reference.state_at(t);
            let off = TrackingError {
                altitude_m: est.nav[idx::R] - x_ref[idx::R],
                speed_mps: est.nav[idx::V] - x_ref[idx::V],
            };
            if let Some(switch_s) = f.policy.event_fires(t, &e, remaining_s, drift, off) {
                ask(f, switch_s);
            }
        }
    }

    /// Switch to the pending reference once it is ready; Some(Completed) when the reference
    /// switched to ends now.
    fn switch_when_ready(&self, f: &mut FlightState, est: &Estimates) -> Option<FlightStatus> {
        let p = f.pending.take()?;
        if !p.ready(f.t) {
            f.pending = Some(p);
            return None;
        }
        self.switch(f, p, &est.eta_g);
        (f.t >= f.active.reference.tf_s - TICK_S).then_some(FlightStatus::Completed)
    }

    /// Fly the pending reference from now, with its own gains (no gains: keep the active
    /// reference, and say so in the replan's record).
    fn switch(&self, f: &mut FlightState, p: Pending, eta_g: &CoeffFactors) {
        let t = f.t;
        let rec = &mut f.replans[p.record];
        match gains_for(self.cfg, &p.reference, eta_g) {
            Ok(gains) => {
                rec.switch_s = t;
                rec.delay_s = (t - p.switch_s).max(0.0);
                f.active = Active {
                    gains,
                    reference: p.reference,
                    eta: p.eta,
                    record: Some(p.record),
                };
            }
            Err(e) => {
                rec.accepted = false;
                rec.path = ReplanPath::Kept;
                rec.note = format!("no gains: {e}");
            }
        }
    }

    /// LQR tracking of the active reference (eqs. 19–26) within the path guard's bounds: the
    /// guidance moment M_g = M_ref − K ΔX, bounded, into the command model.
    fn track(
        &self,
        f: &mut FlightState,
        est: &Estimates,
        x_hat: &[f64; 12],
        lim: &CommandLimits,
    ) -> Option<FlightStatus> {
        let (v, t) = (self.v, f.t);
        let mut x_ref = f.active.reference.state_at(t);
        let c = &f.cmd_model.state;
        let x_ref_pm: [f64; 6] = std::array::from_fn(|i| x_ref[i]);
        let guard = f.guard.update(
            &v,
            &est.eta_g,
            &est.nav,
            [c[0], c[2]],
            (&x_ref_pm, [x_ref[idx::ALPHA], x_ref[idx::SIGMA]]),
            self.guidance_every as f64 * self.dt,
        );
        let binds = guard.binds(x_ref[idx::ALPHA], x_ref[idx::SIGMA]) || guard.binds(c[0], c[2]);
        // Tracking yields to the guard: the LQR tracks the reference's bank and AOA held
        // within the guard's bounds, so it does not fight the bounded command.
        (x_ref[idx::ALPHA], x_ref[idx::SIGMA]) =
            guard.bound_reference(x_ref[idx::ALPHA], x_ref[idx::SIGMA]);
        let u_ref = f.active.reference.control_at(t);
        let gain = match f.active.gains.gain(t, &v, &est.eta_g, &f.active.reference) {
            Ok(g) => g,
            Err(e) => return Some(FlightStatus::GuidanceFailure(e.to_string())),
        };
        let mut dx = state_error(x_hat, &x_ref);
        if binds {
            yield_to_guard(&mut dx);
        }
        let du = -(gain * SVector::<f64, 12>::from(dx));
        f.m_g = std::array::from_fn(|i| {
            (u_ref[i] + du[i]).clamp(-lim.moment_cap[i], lim.moment_cap[i])
        });
        f.cmd_model.moment_n_m = f.m_g;
        None
    }
}

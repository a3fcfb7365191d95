//! How the guidance's moment becomes flow-angle commands (the step the paper leaves open).
//!
//! The LQR's output is a moment, M_g = M_ref + ΔU (eqs. 20, 25), but the attitude controller of
//! eqs. 27–33 tracks flow angles and their rates. The guidance therefore carries its own copy
//! of the attitude equations (eq. 2), the *command model*: its state (α_c, β_c, σ_c, ω_c) is
//! driven by M_g, with the navigation's point-mass state and the estimated lift in the
//! flow-angle rows. Its angles are the "expected flow angles", its eq. 2 rates the "expected
//! rates", and its Euler-equation acceleration ω̇_c the feed-forward of eq. 33 — exactly what the
//! paper says the LQR state provides to the attitude loop. The moment the vehicle then needs is
//! produced by the sliding-mode controller through the real actuators, so actuator lag,
//! effectiveness errors and failures are the attitude loop's to reject, and what it cannot
//! reject reaches the LQR through the measured attitude in ΔX.
//!
//! If the vehicle cannot follow (a failed surface, saturation) the command model would run away
//! from it; when the tracking error exceeds a leash the command model is re-seeded from the
//! measured attitude, and the event is counted.

use crate::dynamics::attitude::{FlowAngleTrig, FlowDrive};
use crate::vehicle::Vehicle;

/// Flow-angle and body-rate commands for the attitude controller at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeCommand {
    /// (α_c, β_c, σ_c), rad.
    pub angles_rad: [f64; 3],
    /// (α̇_c, β̇_c, σ̇_c) of eq. 2, rad/s.
    pub angle_rates_rad_s: [f64; 3],
    /// Body rates ω_c, rad/s.
    pub body_rates_rad_s: [f64; 3],
    /// Body accelerations ω̇_c, rad/s².
    pub body_accel_rad_s2: [f64; 3],
}

/// The guidance's attitude state driven by the guidance moment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandModel {
    /// (α, β, σ, ω_x, ω_y, ω_z) of the command, rad and rad/s.
    pub state: [f64; 6],
    /// Guidance moment M_g currently applied, N·m.
    pub moment_n_m: [f64; 3],
    /// Times the model was re-seeded from the measured attitude.
    pub reseeds: usize,
    /// The flow angles of the last evaluation of eq. 2 with their sines and cosines: a
    /// control period evaluates the command's own state twice (the limit before the command,
    /// the command), and the next period's limit starts from this one's last state.
    trig: ([f64; 3], FlowAngleTrig<f64>),
}

impl CommandModel {
    /// Start at the attitude `att`.
    pub fn new(att: [f64; 6]) -> Self {
        Self {
            state: att,
            moment_n_m: [0.0; 3],
            reseeds: 0,
            trig: (
                [att[0], att[1], att[2]],
                FlowAngleTrig::new(att[0], att[1], att[2]),
            ),
        }
    }

    /// Eq. 2 at the attitude `att` under the moments `m`, the flow angles' sines and cosines
    /// those of the last evaluation when its angles are these.
    fn rhs(
        &mut self,
        vehicle: &Vehicle,
        drive: &FlowDrive,
        att: &[f64; 6],
        m: &[f64; 3],
    ) -> [f64; 6] {
        let angles = [att[0], att[1], att[2]];
        if self.trig.0 != angles {
            self.trig = (angles, FlowAngleTrig::new(att[0], att[1], att[2]));
        }
        drive.attitude_rhs_with_trig(vehicle, att, &self.trig.1, m)
    }

    /// The command at the current state, along the navigation state and estimated lift of
    /// `drive`.
    pub fn command(&mut self, vehicle: &Vehicle, drive: &FlowDrive) -> AttitudeCommand {
        let (state, m) = (self.state, self.moment_n_m);
        let d = self.rhs(vehicle, drive, &state, &m);
        let s = self.state;
        AttitudeCommand {
            angles_rad: [s[0], s[1], s[2]],
            angle_rates_rad_s: [d[0], d[1], d[2]],
            body_rates_rad_s: [s[3], s[4], s[5]],
            body_accel_rad_s2: [d[3], d[4], d[5]],
        }
    }

    /// Advance by `dt_s` with the point-mass state (`drive`) held: one Heun step whose first
    /// stage is `cmd` (the command just issued at the current state), so a control period costs
    /// one new evaluation of eq. 2. The command moves on the guidance's slow time scale (body
    /// accelerations ≤ 0.4–2 °/s²), where Heun's error over 20 ms is below 1e-9 rad.
    pub fn advance(
        &mut self,
        vehicle: &Vehicle,
        drive: &FlowDrive,
        cmd: &AttitudeCommand,
        dt_s: f64,
    ) {
        let m = self.moment_n_m;
        let x = self.state;
        let k1 = [
            cmd.angle_rates_rad_s[0],
            cmd.angle_rates_rad_s[1],
            cmd.angle_rates_rad_s[2],
            cmd.body_accel_rad_s2[0],
            cmd.body_accel_rad_s2[1],
            cmd.body_accel_rad_s2[2],
        ];
        let pred: [f64; 6] = std::array::from_fn(|i| x[i] + dt_s * k1[i]);
        let k2 = self.rhs(vehicle, drive, &pred, &m);
        self.state = std::array::from_fn(|i| x[i] + 0.5 * dt_s * (k1[i] + k2[i]));
    }

    /// Hold the command inside flow-angle limits `lo`…`hi` (α, β, σ), rad: a command past a
    /// limit is put back on it and its rate away from the limit removed, and a command
    /// approaching a limit does so no faster than it can stop there at the angular
    /// accelerations `brake_rad_s2` (the rate toward the limit at most √(2·a·room)); the body
    /// rates are re-derived from eq. 2 so the command stays consistent. A command that stops
    /// at a limit in one step asks the attitude loop for an infinite deceleration, and the
    /// loop overshoots: 1.1° past 35° AOA from a 2.2°/s approach at 8.5 kPa (dispersion run
    /// 72, docs/guidance.md). Returns true if the command was put back on a limit.
    pub fn limit(
        &mut self,
        vehicle: &Vehicle,
        drive: &FlowDrive,
        lo: &[f64; 3],
        hi: &[f64; 3],
        brake_rad_s2: &[f64; 3],
    ) -> bool {
        let (state, m) = (self.state, self.moment_n_m);
        let d = self.rhs(vehicle, drive, &state, &m);
        let mut rates = [d[0], d[1], d[2]];
        let mut clamped = false;
        let mut acted = false;
        for i in 0..3 {
            if self.state[i] > hi[i] {
                self.state[i] = hi[i];
                clamped = true;
            } else if self.state[i] < lo[i] {
                self.state[i] = lo[i];
                clamped = true;
            }
            let up = (2.0 * brake_rad_s2[i] * (hi[i] - self.state[i]).max(0.0)).sqrt();
            let down = -(2.0 * brake_rad_s2[i] * (self.state[i] - lo[i]).max(0.0)).sqrt();
            let r = rates[i].clamp(down, up);
            acted |= r != rates[i];
            rates[i] = r;
        }
        if clamped || acted {
            let s = self.state;
            let w = drive.body_rates_for_angle_rates(vehicle, [s[0], s[1], s[2]], rates);
            self.state[3..6].copy_from_slice(&w);
        }
        clamped
    }

    /// Re-seed from the measured attitude `att` if any flow angle is further than `leash_rad`
    /// from the command; true if it was.
    pub fn leash(&mut self, att: &[f64; 6], leash_rad: f64) -> bool {
        let far = (0..3).any(|i| (att[i] - self.state[i]).abs() > leash_rad);
        if far {
            self.state = *att;
            self.reseeds += 1;
        }
        far
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::CoeffFactors;

    /// A point-mass state of the first minutes of the mission: 58 km, 6300 m/s, level.
    fn pm(v: &Vehicle) -> [f64; 6] {
        [v.earth.radius_m + 58_000.0, 0.0, 0.0, 6300.0, 0.0, 0.5]
    }

    /// Eq. 2's terms along [`pm`] with nominal factors.
    fn drive(v: &Vehicle) -> FlowDrive {
        FlowDrive::new(v, &CoeffFactors::NOMINAL, &pm(v))
    }

    /// The command box (α, β, σ within −4…34°, ±4°, ±88°, rad) and the braking decelerations
    /// of the guidance moment's bound over the inertias (1.5 × the planning moments: 0.6, 3
    /// and 3 °/s² for the default vehicle), rad/s².
    fn box_and_brake(v: &Vehicle) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let d = f64::to_radians;
        let m = v.planning_moment_max_n_m().map(|m| 1.5 * m);
        let i = v.inertia_kg_m2();
        (
            [d(-4.0), d(-4.0), d(-88.0)],
            [d(34.0), d(4.0), d(88.0)],
            [m[1] / i[1], m[2] / i[2], m[0] / i[0]],
        )
    }

    /// A command at `angles` moving at the flow-angle `rates` (eq. 2), rad and rad/s.
    fn moving(v: &Vehicle, angles: [f64; 3], rates: [f64; 3]) -> CommandModel {
        let w = drive(v).body_rates_for_angle_rates(v, angles, rates);
        CommandModel::new([angles[0], angles[1], angles[2], w[0], w[1], w[2]])
    }

    #[test]
    fn a_command_approaching_a_limit_can_stop_there() {
        let v = Vehicle::default();
        let d = f64::to_radians;
        let (lo, hi, brake) = box_and_brake(&v);
        assert!(
            (brake[0] - d(0.6)).abs() < d(0.01),
            "pitch braking {}",
            brake[0].to_degrees()
        );
        // 0.5° below the AOA ceiling at 2.2°/s: at 0.6°/s² it stops in 0.77° only if it
        // slows to √(2·0.6·0.5) = 0.77°/s first.
        let mut c = moving(&v, [d(33.5), 0.0, d(-40.0)], [d(2.2), 0.0, d(-1.0)]);
        assert!(!c.limit(&v, &drive(&v), &lo, &hi, &brake));
        let r = c.command(&v, &drive(&v)).angle_rates_rad_s;
        let stop = (2.0 * brake[0] * d(0.5)).sqrt();
        assert!(
            (r[0] - stop).abs() < 1e-9,
            "AOA rate {:.4}°/s, braking curve {:.4}°/s",
            r[0].to_degrees(),
            stop.to_degrees()
        );
        // The bank, 48° from its limit at 1°/s, is left alone.
        assert!(
            (r[2] - d(-1.0)).abs() < 1e-9,
            "bank rate {}",
            r[2].to_degrees()
        );
        // Far from every limit nothing changes.
        let free = moving(&v, [d(20.0), 0.0, d(-40.0)], [d(2.2), 0.0, d(-1.0)]);
        let mut c = free;
        assert!(!c.limit(&v, &drive(&v), &lo, &hi, &brake));
        assert_eq!(c.state, free.state);
        // Past the ceiling: put back on it, the outward rate removed.
        let mut c = moving(&v, [d(34.2), 0.0, d(-40.0)], [d(0.5), 0.0, 0.0]);
        assert!(c.limit(&v, &drive(&v), &lo, &hi, &brake));
        let r = c.command(&v, &drive(&v)).angle_rates_rad_s;
        assert!(
            (c.state[0] - hi[0]).abs() < 1e-15 && r[0].abs() < 1e-9,
            "{}",
            r[0]
        );
    }

    /// Flown forward under the largest moment toward the ceiling, the braked command slows
    /// down on the braking curve and arrives at the ceiling at a rate the attitude loop can
    /// stop: within 0.1° of it, at most √(2·0.6°/s²·0.1°) = 0.35°/s (unbraked: 2.2°/s and
    /// more).
    #[test]
    fn a_braked_command_arrives_at_the_ceiling_slowly() {
        let v = Vehicle::default();
        let d = f64::to_radians;
        let (lo, hi, brake) = box_and_brake(&v);
        assert!(
            (brake[0] - d(0.6)).abs() < d(0.01),
            "pitch braking {}",
            brake[0].to_degrees()
        );
        let mut c = moving(&v, [d(28.0), 0.0, d(-40.0)], [d(2.2), 0.0, 0.0]);
        // The guidance moment's bound in pitch, toward the ceiling.
        c.moment_n_m = [0.0, brake[0] * v.inertia_kg_m2()[1], 0.0];
        let p = drive(&v);
        let mut near_rate: f64 = 0.0;
        for _ in 0..1500 {
            c.limit(&v, &p, &lo, &hi, &brake);
            let cmd = c.command(&v, &p);
            if hi[0] - c.state[0] < d(0.1) {
                near_rate = near_rate.max(cmd.angle_rates_rad_s[0]);
            }
            c.advance(&v, &p, &cmd, 0.02);
        }
        c.limit(&v, &p, &lo, &hi, &brake);
        assert!(
            near_rate <= d(0.35),
            "arrives at {:.3}°/s",
            near_rate.to_degrees()
        );
        assert!(
            (c.state[0] - hi[0]).abs() < d(0.05),
            "ends at {:.3}°",
            c.state[0].to_degrees()
        );
    }
}

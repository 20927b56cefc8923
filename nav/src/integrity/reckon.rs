//! The pose the flight brakes on while the localization is not trusted: dead-reckoned from the
//! last trusted frame on the attitude stream, as through a scanner gap (`localizer/coast.rs`):
//! the velocity at that frame, the tilt-implied acceleration less drag of every frame since,
//! the heading turned by the gyro. Its uncertainty grows with the
//! same model as a gap's.

use crate::localizer::{Attitude, Estimate};

/// Longest integration step, seconds.
const MAX_STEP_S: f64 = 0.02;

/// The model's constants (from the configuration's dead-reckoning keys).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReckonParams {
    pub drag_per_s: f64,
    pub liftoff_height_m: f64,
    pub accel_sigma_mps2: f64,
    pub velocity_sigma_mps: f64,
}

/// A dead-reckoned pose since the last trusted frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reckoning {
    /// Time of the trusted frame it starts from, seconds.
    pub since: f64,
    /// The estimate it holds (heading_ok false: no scan estimate).
    pub est: Estimate,
}

impl Reckoning {
    /// Start from a trusted frame's estimate with the velocity `vel` (a window's mean).
    pub fn start(e: &Estimate, vel: [f64; 2]) -> Self {
        let est = Estimate {
            vx: vel[0],
            vy: vel[1],
            heading_ok: false,
            lines_used: 0,
            points_matched: 0,
            lines_matched: 0,
            ..*e
        };
        Reckoning { since: e.t, est }
    }

    /// Advance to `t` under the attitude `att`, with heading `yaw` and the height of `z`
    /// (the vertical scanner's, which the fault does not touch).
    pub fn advance(&mut self, t: f64, att: Attitude, yaw: f64, z: (f64, bool), p: &ReckonParams) {
        let span = t - self.est.t;
        if !(span > 0.0 && span.is_finite()) {
            return;
        }
        let e = &mut self.est;
        e.yaw = yaw;
        (e.z, e.height_ok) = z;
        let steps = (span / MAX_STEP_S).ceil().max(1.0);
        let h = span / steps;
        for _ in 0..steps as usize {
            let a = tilt_acceleration(att, e.yaw, [e.vx, e.vy], e.z, p);
            e.x += e.vx * h + 0.5 * a[0] * h * h;
            e.y += e.vy * h + 0.5 * a[1] * h * h;
            e.vx += a[0] * h;
            e.vy += a[1] * h;
        }
        e.t = t;
    }

    /// Bound on the position's error, metres.
    pub fn sigma(&self, p: &ReckonParams) -> f64 {
        let dt = self.est.t - self.since;
        0.5 * p.accel_sigma_mps2 * dt * dt + p.velocity_sigma_mps * dt
    }
}

/// The horizontal acceleration the tilt implies (thrust along body z holding the weight) less
/// drag, in the map frame: the localizer's prediction model (docs/METHOD_NOTES.md, steps 5-7).
fn tilt_acceleration(att: Attitude, psi: f64, vel: [f64; 2], z: f64, p: &ReckonParams) -> [f64; 2] {
    if z < p.liftoff_height_m || !(att.roll.is_finite() && att.pitch.is_finite()) {
        return [0.0; 2];
    }
    crate::tilt::tilt_acceleration(att.roll, att.pitch, psi, vel, p.drag_per_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> ReckonParams {
        ReckonParams {
            drag_per_s: 0.3,
            liftoff_height_m: 0.05,
            accel_sigma_mps2: 0.1,
            velocity_sigma_mps: 0.05,
        }
    }

    #[test]
    fn level_flight_coasts_on_with_drag_and_the_bound_grows() {
        let e = Estimate {
            t: 1.0,
            z: 1.0,
            heading_ok: true,
            ..Estimate::default()
        };
        let mut r = Reckoning::start(&e, [1.0, 0.0]);
        r.advance(2.0, Attitude::default(), 0.0, (1.0, true), &params());
        // v = exp(-0.3 t): travelled (1 - exp(-0.3)) / 0.3 = 0.864 m
        assert!((r.est.x - 0.864).abs() < 0.005, "x {}", r.est.x);
        assert!((r.est.vx - (-0.3f64).exp()).abs() < 0.005);
        assert!(!r.est.heading_ok);
        assert!((r.sigma(&params()) - 0.1).abs() < 1e-9);
    }

    #[test]
    fn a_tilt_brakes_along_the_heading() {
        let e = Estimate {
            t: 0.0,
            z: 1.0,
            yaw: std::f64::consts::FRAC_PI_2, // facing map +y
            ..Estimate::default()
        };
        let mut r = Reckoning::start(&e, [0.0, 1.0]);
        // NED pitch nose-up positive: a nose-up tilt accelerates backwards
        let att = Attitude {
            roll: 0.0,
            pitch: 0.1,
            yaw_rate: None,
        };
        r.advance(0.5, att, e.yaw, (1.0, true), &params());
        assert!(r.est.vy < 0.6, "vy {}", r.est.vy);
        assert!(r.est.vx.abs() < 1e-9);
    }
}

//! Step 4 of a frame: the heading on the alpha grid, predicted by the gyro when the autopilot
//! reports one, else (beyond the paper, `motion_prediction`) by the previous frames' rate.

use super::{Attitude, Localizer};
use crate::config::GyroSource;
use crate::heading::HeadingUpdate;

impl Localizer {
    /// The gyro's yaw rate (MAVLink: clockwise positive) when there is one to use.
    pub(super) fn gyro_rate(&self, att: Attitude) -> Option<f64> {
        match self.cfg.gyro {
            GyroSource::Auto => att.yaw_rate.filter(|r| r.is_finite()),
            GyroSource::Absent => None,
        }
    }

    /// Step 4: the heading on the alpha grid, predicted by the gyro when there is one, else
    /// (beyond the paper) by the heading rate of the previous frames.
    pub(super) fn track_heading(&mut self, att: Attitude, dt: f64) -> HeadingUpdate {
        let c = &self.cfg;
        let gate = c.heading_max_step_deg.to_radians();
        // MAVLink yaw rate is clockwise positive; map yaw is counter-clockwise.
        let (prediction, max_step) = match self.gyro_rate(att) {
            Some(r) if c.gyro_prediction && dt > 0.0 => (-r * dt, gate),
            // A missing gyro is unknown, not "not turning": a constant-rate prediction whose
            // error is the yaw acceleration over the frame, gated accordingly.
            None if c.motion_prediction && dt > 0.0 => (
                self.heading_rate * dt,
                gate + c.motion_yaw_accel_dps2.to_radians() * dt * dt,
            ),
            _ => (0.0, f64::INFINITY),
        };
        let with_gyro = self.gyro_rate(att).is_some();
        self.heading.set_weighting(if with_gyro {
            self.cfg.heading_weight
        } else {
            self.cfg.heading_weight_without_gyro
        });
        let hu = self
            .heading
            .update_within(&mut self.lines, prediction, max_step);
        self.update_heading_rate(&hu, dt);
        hu
    }

    /// The heading rate as the velocity is filtered (`velocity_tau_s`): differenced headings
    /// over a short frame interval are noisy rates. A frame without lines keeps the rate; a
    /// gap restarts it from rest.
    fn update_heading_rate(&mut self, hu: &HeadingUpdate, dt: f64) {
        if dt <= 0.0 {
            self.heading_rate = 0.0;
        } else if hu.ok {
            let k = dt / (self.cfg.velocity_tau_s + dt);
            self.heading_rate += k * (hu.dpsi / dt - self.heading_rate);
        }
    }
}

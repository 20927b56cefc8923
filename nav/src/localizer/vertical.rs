//! Step 8 of a frame: the vertical scan's height, the ceiling above it and the vertical
//! velocity on the vertical scanner's own clock.

use super::{Attitude, Localizer};
use crate::scan::Scan;

impl Localizer {
    /// Process one vertical scan; updates the height used by the next estimates.
    pub fn process_vertical(&mut self, scan: &Scan, att: Attitude) {
        let r = self.height.process(scan, att.roll, att.pitch);
        self.height_ok = r.ok;
        if !r.ok {
            return; // hold the last height; the flag tells the caller
        }
        if let Some(c) = r.ceiling {
            self.ceiling = Some(r.height + c);
        }
        let t = scan.timestamp_s;
        // The vertical scanner has its own clock: differences of its own stamps only.
        if let Some(last) = self.last_vertical_t {
            let dt = t - last;
            if dt > 0.0
                && dt
                    <= self
                        .cfg
                        .scanner_loss_timeout_s
                        .max(2.0 * self.height.period())
            {
                let k = dt / (self.cfg.vertical_velocity_tau_s + dt);
                self.vz += k * ((r.height - self.z) / dt - self.vz);
            } else {
                self.vz = 0.0;
            }
        }
        self.last_vertical_t = Some(t);
        self.z = r.height;
        self.est.z = self.z;
        self.est.vz = self.vz;
        self.est.height_ok = true;
    }
}

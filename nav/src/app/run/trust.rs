//! The frame's estimate judged (`orthonav::integrity`): what the flight, the autopilot's vision
//! input and the trajectory get when the localization is not trusted.

use super::Navigator;
use orthonav::integrity::{FrameEvidence, Trust};
use orthonav::localizer::{Attitude, Estimate};
use orthonav::scan::Scan;

/// What a frame hands on.
pub(super) struct Flown {
    /// For the flight: the localizer's estimate, or while it is distrusted the dead-reckoned
    /// one (`heading_ok` false: a frame that coasted), `None` once that is too uncertain.
    pub flight: Option<Estimate>,
    /// For VISION_POSITION_ESTIMATE and the trajectory file: what the navigator believes
    /// (every scan is answered with one, docs/CONTRACT.md "Lockstep").
    pub belief: Estimate,
}

impl Navigator {
    /// Judge the frame's estimate; without a judgement it is flown as it is.
    pub(super) fn judge(&mut self, scan: &Scan, att: Attitude, est: Estimate) -> Flown {
        let trusted = Flown {
            flight: Some(est),
            belief: est,
        };
        let (Some(integrity), Some(tr)) = (self.integrity.as_mut(), self.tracking.as_ref()) else {
            return trusted;
        };
        let was_trusted = integrity.trusted();
        let ev = FrameEvidence {
            est: &est,
            lines: tr.localizer.lines(),
            valid_beams: valid_beams(scan, self.config.dmin_m, self.config.dmax_m),
            att,
            // MAVLink's yaw is clockwise, the map's counter-clockwise.
            autopilot_yaw: self.autopilot.input.yaw_ned.map(|y| -y),
        };
        let trust = integrity.judge(&ev);
        match trust {
            Trust::Trusted => {
                if !was_trusted {
                    note!(
                        "integrity [{:.3} s]: the localization agrees again: trusted",
                        est.t
                    );
                }
                trusted
            }
            Trust::Distrusted { belief, fly, why } => {
                if let Some(why) = why {
                    note!(
                        "integrity [{:.3} s]: {why}: localization not trusted",
                        est.t
                    );
                }
                Flown {
                    flight: fly.then_some(belief),
                    belief,
                }
            }
        }
    }
}

/// Beams with a range within the scanner's limits (the rest are error codes or out of range).
fn valid_beams(scan: &Scan, dmin_m: f64, dmax_m: f64) -> usize {
    let (lo, hi) = (dmin_m * 1000.0, dmax_m * 1000.0);
    scan.ranges_mm
        .iter()
        .filter(|&&r| f64::from(r) >= lo && f64::from(r) <= hi)
        .count()
}

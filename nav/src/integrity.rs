//! Whether the localization can be trusted this frame (beyond the paper, docs/METHOD_NOTES.md
//! "Localization integrity"). The method always returns a pose; under heavy range noise, most
//! beams missing or a heading aliased by a sudden turn, that pose is wrong and flying on it
//! crashes. Each frame is judged by what a wrong pose leaves behind:
//!
//! - the scan's structure: the share of its beams on straight lines of usable length, and how
//!   straight they are (range noise scatters the points off every line);
//! - the matches: a frame with no feature associated has nothing that fixes its pose;
//! - the heading's change against the gyro's: a turn the gyro did not see, near the alias
//!   limit alpha/2, cannot be told from its alias (a multiple of alpha away);
//! - the pose against the one the last trusted frames predict: a jump no motion explains.
//!
//! Once a frame fails, the pose is not trusted until frames pass again and agree with the
//! pose dead-reckoned from the last trusted one (`reckon`) within its uncertainty. Meanwhile
//! the flight is given that dead-reckoned pose as a frame that coasted (not a usable
//! estimate): it brakes on it, holds, and lands in place when trust does not come back, as it
//! does when the scanner falls silent.

mod reckon;

pub use reckon::{ReckonParams, Reckoning};

use crate::config::Config;
use crate::lines::Line;
use crate::localizer::{Attitude, Estimate};
use crate::modop::wrap_pi;
use std::collections::VecDeque;

/// The bounds of the judgement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegrityParams {
    /// Least share of the scan's valid beams on lines of `min_line_m` or longer.
    pub min_line_share: f64,
    pub min_line_m: f64,
    /// Below this share, the lines' point-weighted rms may not exceed `max_line_rms_m`
    /// (range noise scatters points off the lines and bends what is left; missing beams
    /// shorten the lines but leave them straight).
    pub noisy_line_share: f64,
    pub max_line_rms_m: f64,
    /// Largest disagreement of the heading's change with the gyro's, radians.
    pub max_heading_dev: f64,
    /// Largest jump of the position from the predicted one, metres, plus the acceleration
    /// limit's half a_max dt^2.
    pub max_jump_m: f64,
    pub max_accel_mps2: f64,
    /// After distrust, the pose must agree with the dead-reckoned one within this many of its
    /// sigmas (and at least `recover_min_m`).
    pub recover_sigmas: f64,
    pub recover_min_m: f64,
    /// ... and its heading within this of the dead-reckoned one, radians, for `recover_s`.
    pub recover_heading: f64,
    pub recover_s: f64,
    /// The window of trusted positions whose mean velocity a reckoning starts from, seconds.
    pub velocity_window_s: f64,
    pub reckon: ReckonParams,
}

impl IntegrityParams {
    pub fn from_config(c: &Config) -> Self {
        IntegrityParams {
            min_line_share: c.integrity_min_line_share,
            min_line_m: c.heading_min_line_m,
            noisy_line_share: c.integrity_noisy_line_share,
            max_line_rms_m: c.integrity_max_line_rms_m,
            // A turn the gyro did not see, near the alias limit alpha/2, cannot be told from
            // its alias.
            max_heading_dev: (0.5 * c.alpha_deg - c.integrity_alias_margin_deg).to_radians(),
            max_jump_m: c.integrity_max_jump_m,
            max_accel_mps2: c.max_accel_xy_mps2,
            recover_sigmas: 3.0,
            recover_min_m: c.integrity_recover_m,
            recover_heading: c.integrity_recover_deg.to_radians(),
            recover_s: c.integrity_recover_s,
            velocity_window_s: c.dead_reckon_velocity_window_s,
            reckon: ReckonParams {
                drag_per_s: c.drag_per_s,
                liftoff_height_m: c.liftoff_height_m,
                accel_sigma_mps2: c.dead_reckon_accel_sigma_mps2,
                velocity_sigma_mps: c.dead_reckon_velocity_sigma_mps,
            },
        }
    }
}

/// What one frame offers the judgement.
#[derive(Debug, Clone, Copy)]
pub struct FrameEvidence<'a> {
    pub est: &'a Estimate,
    pub lines: &'a [Line],
    /// Beams of the scan with a range (not an error code).
    pub valid_beams: usize,
    pub att: Attitude,
    /// The heading of the autopilot's own attitude estimate in the map's sense, radians: the
    /// frame of the vision poses it fuses, so the map's up to its fusion lag.
    pub autopilot_yaw: Option<f64>,
}

/// The figures a frame was judged by (for the trace and the tests).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Figures {
    pub line_share: f64,
    pub line_rms_m: f64,
    pub matches: usize,
    pub heading_dev: f64,
    pub jump_m: f64,
}

/// The judgement of one frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Trust {
    /// Fly on the localizer's estimate.
    Trusted,
    /// Do not: the dead-reckoned estimate (the localizer's own when there is none to reckon
    /// from), to fly on while `fly` (within `dead_reckon_max_sigma_m`). `why` is set on the
    /// frame trust was lost, for the log.
    Distrusted {
        belief: Estimate,
        fly: bool,
        why: Option<String>,
    },
}

/// The last trusted frame's state and the distrust since, if any.
pub struct Integrity {
    p: IntegrityParams,
    alpha: f64,
    max_sigma_m: f64,
    /// The last trusted estimate and the gyro's heading then.
    anchor: Option<(Estimate, f64)>,
    /// The yaw rate integrated (map sense), radians; the last rate and its time.
    gyro_psi: f64,
    gyro_at: Option<(f64, f64)>,
    /// The distrust came from the heading: the reckoning's heading is unknown too.
    heading_lost: bool,
    /// Since when the frames have passed and agreed with the reckoning, while distrusted.
    agreeing_since: Option<f64>,
    /// Time and position of the trusted frames within the velocity window.
    recent: VecDeque<(f64, [f64; 2])>,
    reckoning: Option<Reckoning>,
    pub figures: Figures,
}

impl Integrity {
    pub fn new(cfg: &Config) -> Self {
        Integrity {
            p: IntegrityParams::from_config(cfg),
            alpha: cfg.alpha(),
            max_sigma_m: cfg.dead_reckon_max_sigma_m,
            anchor: None,
            gyro_psi: 0.0,
            gyro_at: None,
            agreeing_since: None,
            heading_lost: false,
            recent: VecDeque::new(),
            reckoning: None,
            figures: Figures::default(),
        }
    }

    /// Whether the estimate is trusted now, after judging this frame.
    pub fn trusted(&self) -> bool {
        self.reckoning.is_none()
    }

    /// Judge a frame of the localizer (after it produced `ev.est`).
    pub fn judge(&mut self, ev: &FrameEvidence) -> Trust {
        self.gyro_sample(ev.est.t, ev.att.yaw_rate);
        self.figures = self.measure(ev);
        let failed = self.failed_check(&self.figures);
        match (self.reckoning.is_some(), failed) {
            (false, None) => {
                self.accept(ev);
                Trust::Trusted
            }
            (false, Some(why)) => {
                let start = self
                    .anchor
                    .map(|(a, _)| Reckoning::start(&a, self.mean_velocity(&a)));
                self.reckoning = start;
                // A turn the gyro did not see leaves our heading unknown: the tilt's
                // acceleration cannot be put in the map with it, nor brakes be aimed.
                self.heading_lost = self.figures.heading_dev > self.p.max_heading_dev;
                let (belief, fly) = self.advance(ev);
                Trust::Distrusted {
                    belief,
                    fly,
                    why: Some(why),
                }
            }
            (true, failed) => {
                let (belief, fly) = self.advance(ev);
                let t = ev.est.t;
                let agreeing = failed.is_none() && self.agrees_with_reckoning(ev.est);
                self.agreeing_since = agreeing.then(|| self.agreeing_since.unwrap_or(t));
                if self
                    .agreeing_since
                    .is_some_and(|since| t - since >= self.p.recover_s)
                {
                    self.reckoning = None;
                    self.agreeing_since = None;
                    self.accept(ev);
                    Trust::Trusted
                } else {
                    Trust::Distrusted {
                        belief,
                        fly,
                        why: None,
                    }
                }
            }
        }
    }

    fn measure(&self, ev: &FrameEvidence) -> Figures {
        let (mut on_lines, mut sq) = (0usize, 0.0);
        for l in ev.lines.iter().filter(|l| l.length >= self.p.min_line_m) {
            let n = l.end - l.start;
            on_lines += n;
            sq += n as f64 * l.rms * l.rms;
        }
        let e = ev.est;
        let (heading_dev, jump_m) = match (self.anchor, self.reckoning) {
            (Some((a, gyro_a)), None) => {
                let dt = (e.t - a.t).max(0.0);
                let pred = [a.x + a.vx * dt, a.y + a.vy * dt];
                let jump = (e.x - pred[0]).hypot(e.y - pred[1]);
                let allowed = self.p.max_jump_m + 0.5 * self.p.max_accel_mps2 * dt * dt;
                let dev = wrap_pi((e.yaw - a.yaw) - (self.gyro_psi - gyro_a)).abs();
                (dev, jump / allowed * self.p.max_jump_m)
            }
            _ => (0.0, 0.0),
        };
        Figures {
            line_share: on_lines as f64 / ev.valid_beams.max(1) as f64,
            line_rms_m: if on_lines > 0 {
                (sq / on_lines as f64).sqrt()
            } else {
                0.0
            },
            matches: e.points_matched + e.lines_matched,
            heading_dev,
            jump_m,
        }
    }

    /// An attitude sample's yaw rate at `t` (scan timeline): the heading turned by the rate
    /// held since the previous sample (MAVLink's rate is clockwise, the map's heading
    /// counter-clockwise); no gyro, no turn.
    pub fn gyro_sample(&mut self, t: f64, yaw_rate: Option<f64>) {
        if !t.is_finite() {
            return;
        }
        if let Some((last, rate)) = self.gyro_at {
            if t > last {
                self.gyro_psi = wrap_pi(self.gyro_psi - rate * (t - last));
            } else {
                return; // older than the last sample: already counted
            }
        }
        self.gyro_at = Some((t, yaw_rate.filter(|r| r.is_finite()).unwrap_or(0.0)));
    }

    fn failed_check(&self, f: &Figures) -> Option<String> {
        let p = &self.p;
        if f.line_share < p.min_line_share {
            Some(format!(
                "{:.0} % of the beams on lines",
                100.0 * f.line_share
            ))
        } else if f.line_share < p.noisy_line_share && f.line_rms_m > p.max_line_rms_m {
            Some(format!(
                "{:.0} % of the beams on lines, {:.3} m rms",
                100.0 * f.line_share,
                f.line_rms_m
            ))
        } else if f.matches == 0 && self.anchor.is_some() {
            Some("nothing associated".into())
        } else if f.heading_dev > p.max_heading_dev {
            Some(format!(
                "heading turned {:.1} deg more than the gyro saw ({:.0} % of alpha)",
                f.heading_dev.to_degrees(),
                100.0 * f.heading_dev / self.alpha
            ))
        } else if f.jump_m > p.max_jump_m {
            Some(format!("the pose jumped {:.2} m", f.jump_m))
        } else {
            None
        }
    }

    /// The reckoning advanced to this frame, and whether it is still within its bound (no
    /// reckoning: the localizer's estimate, not to fly on).
    fn advance(&mut self, ev: &FrameEvidence) -> (Estimate, bool) {
        let (Some(r), Some((a, gyro_a))) = (self.reckoning.as_mut(), self.anchor) else {
            let e = Estimate {
                heading_ok: false,
                ..*ev.est
            };
            return (e, false);
        };
        // With our heading in doubt, the autopilot's own (its attitude estimate integrated the
        // turn) aims the brakes; sent back as the vision yaw it pulls nothing.
        let (yaw, aimed) = match (self.heading_lost, ev.autopilot_yaw) {
            (false, _) => (wrap_pi(a.yaw + self.gyro_psi - gyro_a), true),
            (true, Some(ap)) => (ap, true),
            (true, None) => (wrap_pi(a.yaw + self.gyro_psi - gyro_a), false),
        };
        r.advance(
            ev.est.t,
            ev.att,
            yaw,
            (ev.est.z, ev.est.height_ok),
            &self.p.reckon,
        );
        let fly = aimed && r.sigma(&self.p.reckon) <= self.max_sigma_m;
        (r.est, fly)
    }

    fn agrees_with_reckoning(&self, e: &Estimate) -> bool {
        let Some(r) = self.reckoning else { return true };
        let bound = (self.p.recover_sigmas * r.sigma(&self.p.reckon)).max(self.p.recover_min_m);
        let off = (e.x - r.est.x).hypot(e.y - r.est.y);
        off <= bound && wrap_pi(e.yaw - r.est.yaw).abs() <= self.p.recover_heading
    }

    fn accept(&mut self, ev: &FrameEvidence) {
        let e = *ev.est;
        self.anchor = Some((e, self.gyro_psi));
        while self
            .recent
            .front()
            .is_some_and(|&(t, _)| e.t - t > self.p.velocity_window_s || t > e.t)
        {
            self.recent.pop_front();
        }
        self.recent.push_back((e.t, [e.x, e.y]));
    }

    /// The mean velocity over the window of trusted frames (the per-frame filter's at 40 Hz
    /// carries a few tenths of a m/s of noise), the estimate's own when the window is short.
    fn mean_velocity(&self, a: &Estimate) -> [f64; 2] {
        match (self.recent.front(), self.recent.back()) {
            (Some(&(t0, p0)), Some(&(t1, p1))) if t1 - t0 >= 0.5 * self.p.velocity_window_s => {
                [(p1[0] - p0[0]) / (t1 - t0), (p1[1] - p0[1]) / (t1 - t0)]
            }
            _ => [a.vx, a.vy],
        }
    }
}

#[cfg(test)]
mod tests;

//! Scanner gaps (beyond the paper): the pose is dead-reckoned through a gap on the attitude
//! stream (the last velocity and the tilt-implied acceleration of every sample, less drag), its
//! uncertainty bounded by a model of both errors; the first frame after the gap associates
//! around that prediction, not around the pose where the scans stopped, with gates widened by
//! the uncertainty. A wider gate could fit a repeated structure one period away (door jambs
//! along a corridor), so the widened match is refined at the normal gates and kept only when
//! it fits better than the prediction itself: when both fit, the prediction wins.

use super::{level_if_unknown, Attitude, Estimate, Localizer};
use crate::association::Gates;
use crate::odometry::Solution;

/// The dead-reckoned state since the last horizontal frame.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct Coast {
    /// Time of the frame it starts from (scan timeline, seconds).
    since: f64,
    /// Time it holds at.
    t: f64,
    pos: [f64; 2],
    vel: [f64; 2],
}

/// Scan time a gap may run past the last attitude sample and still count as elapsed, seconds.
const UNCOVERED_MAX_S: f64 = 0.25;

/// Longest integration step, seconds (attitude samples come at 50-100 Hz).
const MAX_STEP_S: f64 = 0.02;

impl Localizer {
    /// Advance the dead-reckoned pose to `t` (scan timeline) with the attitude sample of that
    /// instant, held since the previous one. Nothing happens before the map frame exists, for
    /// times not after the last frame, or beyond `dead_reckon_max_s` of silence; the state
    /// restarts from every new frame, which it never changes unless the frame ends a gap.
    pub fn propagate(&mut self, t: f64, att: Attitude) {
        let Some(last) = self.last_t else { return };
        let c = &self.cfg;
        if !(c.dead_reckon && self.reference.valid && t.is_finite() && t > last)
            || t - last > c.dead_reckon_max_s
        {
            return;
        }
        let att = level_if_unknown(att);
        let mut s = match self.coast {
            Some(s) if s.since == last => s,
            _ => Coast {
                since: last,
                t: last,
                pos: self.pos,
                vel: self.coast_start_velocity(),
            },
        };
        if t <= s.t {
            return;
        }
        let psi = self.heading.psi();
        let steps = ((t - s.t) / MAX_STEP_S).ceil().max(1.0);
        let h = (t - s.t) / steps;
        for _ in 0..steps as usize {
            let a = self.tilt_acceleration_at(att, psi, s.vel);
            for ((p, v), a) in s.pos.iter_mut().zip(s.vel.iter_mut()).zip(a) {
                *p += *v * h + 0.5 * a * h * h;
                *v += a * h;
            }
        }
        s.t = t;
        self.coast = Some(s);
    }

    /// Bound on the dead-reckoned position's error after `dt` of silence, metres.
    fn coast_sigma(&self, dt: f64) -> f64 {
        let c = &self.cfg;
        0.5 * c.dead_reckon_accel_sigma_mps2 * dt * dt + c.dead_reckon_velocity_sigma_mps * dt
    }

    /// While the horizontal scanner is silent: the dead-reckoned estimate (heading kept, no
    /// matches) and its uncertainty in metres; `None` before a gap or when nothing was
    /// propagated. The flight brakes on it; it is no scan estimate (`heading_ok` is false).
    pub fn coast_estimate(&self) -> Option<(Estimate, f64)> {
        let s = self.coast.filter(|s| Some(s.since) == self.last_t)?;
        let e = Estimate {
            t: s.t,
            x: s.pos[0],
            y: s.pos[1],
            vx: s.vel[0],
            vy: s.vel[1],
            heading_ok: false,
            lines_used: 0,
            points_matched: 0,
            lines_matched: 0,
            ..self.est
        };
        Some((e, self.coast_sigma(s.t - s.since)))
    }

    /// The first frame after a gap (before `last_t` moves on): the dead-reckoned pose and
    /// velocity become the state the frame predicts from. False when there is none (dead
    /// reckoning off, no map yet, no attitude sample, a gap beyond the bound): the caller
    /// restarts from rest.
    /// Only the time the attitude stream covers is dead-reckoned: a scan time beyond it by more
    /// than `UNCOVERED_MAX_S` is the scanner's clock jumping, not time passing.
    pub(super) fn resume_from_gap(&mut self, t: f64, att: Attitude) -> bool {
        let covered = match self.coast {
            Some(s) if Some(s.since) == self.last_t => s.t,
            _ => return false,
        };
        if t - covered <= UNCOVERED_MAX_S {
            self.propagate(t, att);
        }
        match self.coast.take() {
            Some(s) if Some(s.since) == self.last_t => {
                self.reacquire_sigma = self.coast_sigma(t - s.since);
                self.restart_motion(s.pos, s.vel, self.reacquire_sigma);
                true
            }
            _ => false,
        }
    }

    /// The gates widened by the uncertainty after a gap (capped by `reacquire_gate_max_m`).
    fn reacquire_gates(&self) -> Gates {
        let g = self.gates;
        let cap = self.cfg.reacquire_gate_max_m;
        let widen = |base: f64| (base + 2.0 * self.reacquire_sigma).min(cap).max(base);
        Gates {
            point: widen(g.point),
            line_offset: widen(g.line_offset),
            ..g
        }
    }

    /// Steps 5-7 with the normal gates around `t_pred`; after a gap also the widened match,
    /// refined at the normal gates and kept only when it has more support than the
    /// prediction's own (both fitting: the prediction wins, a period away never does).
    pub(super) fn associate_and_solve(&mut self, t_pred: [f64; 2]) -> Solution {
        let gates = self.gates;
        let at_pred = self.match_at(t_pred, gates);
        if self.reacquire_sigma <= 0.0 {
            return at_pred;
        }
        self.reacquire_sigma = 0.0;
        let wide = self.match_at(t_pred, self.reacquire_gates());
        if !wide.t.iter().all(|v| v.is_finite()) {
            return self.match_at(t_pred, gates);
        }
        let refined = self.match_at(wide.t, gates);
        let support = |s: &Solution| s.points_used + s.lines_used;
        if support(&refined) > support(&at_pred) && refined.t.iter().all(|v| v.is_finite()) {
            refined
        } else {
            // the matches of the chosen solution are the ones left in the buffers
            self.match_at(t_pred, gates)
        }
    }

    fn match_at(&mut self, t_pred: [f64; 2], gates: Gates) -> Solution {
        self.associate(t_pred, &gates);
        self.solve(t_pred, &gates)
    }
}

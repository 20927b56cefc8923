//! Step 4 of a frame: the heading on the alpha grid, predicted by the gyro when the autopilot
//! reports one, else (beyond the paper) by the turn read from the scans (`turn_from_scans`) or
//! the previous frames' rate (`motion_prediction`).

use super::{Attitude, Localizer};
use crate::config::GyroSource;
use crate::heading::{BeliefParams, HeadingUpdate, Turn, TurnParams};
use crate::modop::wrap_pi;

/// A rotation prediction: the turn since the last frame, the gate around it, and its standard
/// deviation (infinite: no prediction worth the name).
struct Prediction {
    turn: f64,
    gate: f64,
    sigma: f64,
}

const NONE: Prediction = Prediction {
    turn: 0.0,
    gate: f64::INFINITY,
    sigma: f64::INFINITY,
};

impl Localizer {
    /// The gyro's yaw rate (MAVLink: clockwise positive) when there is one to use.
    pub(super) fn gyro_rate(&self, att: Attitude) -> Option<f64> {
        match self.cfg.gyro {
            GyroSource::Auto => att.yaw_rate.filter(|r| r.is_finite()),
            GyroSource::Absent => None,
        }
    }

    /// Step 4: the heading on the alpha grid, predicted by the gyro when there is one, else
    /// (beyond the paper) by the scans' turn or the heading rate of the previous frames.
    pub(super) fn track_heading(&mut self, att: Attitude, dt: f64) -> HeadingUpdate {
        let with_gyro = self.gyro_rate(att).is_some();
        let pred = self.predict_rotation(att, dt);
        self.heading.set_weighting(if with_gyro {
            self.cfg.heading_weight
        } else {
            self.cfg.heading_weight_without_gyro
        });
        let hu = if !with_gyro && self.cfg.heading_belief {
            let bp = BeliefParams {
                sigma_pred: pred.sigma,
                grid_sigma: self.cfg.grid_sigma_deg.to_radians(),
                p_wall: self.cfg.p_wall,
                count_by_fit: self.cfg.belief_count_by_fit,
            };
            self.heading
                .update_with_belief(&mut self.lines, pred.turn, &bp)
        } else {
            // With a gyro, the scans' turn is the witness a far consensus needs.
            let witness = (with_gyro && self.cfg.turn_from_scans && dt > 0.0)
                .then(|| self.turn_since_last(dt))
                .flatten()
                .map(|t| t.psi);
            self.heading
                .update_witnessed(&mut self.lines, pred.turn, pred.gate, witness)
        };
        self.update_heading_rate(&hu, dt);
        hu
    }

    /// The rotation expected since the last frame and how far to trust it.
    fn predict_rotation(&mut self, att: Attitude, dt: f64) -> Prediction {
        let c = &self.cfg;
        let gate = c.heading_max_step_deg.to_radians();
        if dt <= 0.0 {
            return NONE;
        }
        match self.gyro_rate(att) {
            // MAVLink yaw rate is clockwise positive; map yaw is counter-clockwise.
            Some(r) if c.gyro_prediction => Prediction {
                turn: -r * dt,
                gate,
                sigma: gate,
            },
            Some(_) => NONE,
            // Beyond the paper: the turn read from this frame's and the previous frame's lines.
            None if c.turn_from_scans => {
                let floor = c.turn_sigma_deg.to_radians();
                match self.scans_turn(dt) {
                    Some(t) => Prediction {
                        turn: wrap_pi(t.psi - self.heading.psi()),
                        gate,
                        sigma: t.sigma.hypot(floor),
                    },
                    None => NONE,
                }
            }
            // A missing gyro is unknown, not "not turning": a constant-rate prediction whose
            // error is the yaw acceleration over the frame, gated accordingly.
            None if c.motion_prediction => {
                let gate = gate + c.motion_yaw_accel_dps2.to_radians() * dt * dt;
                Prediction {
                    turn: self.heading_rate * dt,
                    gate,
                    sigma: gate,
                }
            }
            None => NONE,
        }
    }

    /// The turn since the previous frame, read from both frames' lines.
    fn turn_since_last(&mut self, dt: f64) -> Option<Turn> {
        let c = &self.cfg;
        let p = TurnParams {
            max_turn: c.turn_max_deg.to_radians(),
            tol: c.heading_outlier_deg.to_radians(),
            offset_gate: c.turn_offset_gate_m,
            min_overlap: c.line_min_overlap_m,
            min_line: c.heading_min_line_m,
        };
        let t_pred = [self.vel[0] * dt, self.vel[1] * dt];
        self.turn.estimate(&self.lines, t_pred, &p)
    }

    /// The turn since the previous frame from the lines' pairs; where fewer than two agree
    /// (one pair is no consensus) or their turn is less certain than `turn_points_sigma_deg`,
    /// from the points (`turn_from_points`), starting from the pairs' turn, from no turn and
    /// from the heading rate.
    fn scans_turn(&mut self, dt: f64) -> Option<Turn> {
        let lines = self.turn_since_last(dt);
        let sure = self.cfg.turn_points_sigma_deg.to_radians();
        if !self.cfg.turn_from_points || lines.is_some_and(|t| t.pairs >= 2 && t.sigma <= sure) {
            return lines;
        }
        let pair = lines.map(|t| wrap_pi(t.psi - self.heading.psi()));
        let starts = [pair.unwrap_or(0.0), 0.0, self.heading_rate * dt];
        self.turn_from_points(dt, &starts).or(lines)
    }

    /// The turn since the previous frame from aligning both frames' points, from each of
    /// `starts` (turns, radians).
    fn turn_from_points(&mut self, dt: f64, starts: &[f64]) -> Option<Turn> {
        let t_pred = [self.vel[0] * dt, self.vel[1] * dt];
        self.point_turn.estimate(&self.pts, t_pred, starts)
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

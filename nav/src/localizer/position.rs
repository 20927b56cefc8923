//! Steps 5-7 of a frame: predict the position (with the tilt's acceleration), associate with
//! the reference frame, solve, filter the velocity; then the keyframe policy.

use super::{Attitude, Localizer};
use crate::association::Gates;
use crate::config::Config;
use crate::config::TranslationMode;
use crate::modop::wrap_pi;
use crate::odometry::{self, Solution};
use crate::refine::{refine, refine_on_surfaces, RefineParams, SurfaceParams};
use crate::surfaces::FitParams;

impl Localizer {
    /// Steps 5-7: the position against the reference frame; returns the point and line matches
    /// used (none before there is a reference).
    pub(super) fn track_position(&mut self, att: Attitude, psi: f64, dt: f64) -> (usize, usize) {
        // Beyond the paper: the tilt is the horizontal acceleration (thrust along body z holding
        // the weight, less the drag), so the prediction follows the vehicle along directions the
        // walls leave unobserved (a corridor's axis while it accelerates and the far end wall
        // drops out of the tilted scan plane).
        let acc = self.tilt_acceleration(att, psi);
        if !self.reference.valid {
            return (0, 0);
        }
        let t_pred = self.predict(acc, dt);
        let sol = self.associate_and_solve(t_pred);
        // Never let a degenerate solve poison the state: fall back to the prediction.
        let t_sol = if sol.t.iter().all(|v| v.is_finite()) {
            sol.t
        } else {
            t_pred
        };
        let t_sol = if self.cfg.dense_refine {
            self.refine_dense(t_sol, psi)
        } else {
            t_sol
        };
        // A frame of a cluttered room may share a line and two corners with its reference; one
        // wrong pair then moves it by a decimetre, where every point of the scan does not.
        let few = sol.points_used + sol.lines_used < self.cfg.surface_refine_below_matches;
        let t_sol = if self.cfg.surface_refine && few {
            self.refine_surfaces(t_sol, psi)
        } else {
            t_sol
        };
        let r = &self.reference;
        let new_pos = [r.pos[0] + t_sol[0], r.pos[1] + t_sol[1]];
        self.update_velocity(new_pos, acc, dt, &sol);
        self.pos = new_pos;
        self.remember_position();
        (sol.points_used, sol.lines_used)
    }

    /// The translation refined with every point against the reference's lines (beyond the
    /// paper, `dense_refine`).
    fn refine_dense(&mut self, t_sol: [f64; 2], psi: f64) -> [f64; 2] {
        let (s, c) = psi.sin_cos();
        self.cur_dense.clear();
        self.cur_dense.extend(
            self.pts
                .iter()
                .map(|b| [c * b.p[0] - s * b.p[1], s * b.p[0] + c * b.p[1]]),
        );
        let g = self.cfg.dense_gate_m;
        let p = RefineParams {
            gates: [g, 0.5 * g, 0.25 * g],
            margin: 0.1,
            cauchy: self.cfg.dense_cauchy_m,
            min_points: 10,
            degeneracy_ratio: self.cfg.degeneracy_ratio,
        };
        refine(&self.cur_dense, &self.reference.lines, t_sol, &p).0
    }

    /// The translation refined with every point against the reference scan's surfaces (beyond
    /// the paper, `surface_refine`).
    fn refine_surfaces(&mut self, t_sol: [f64; 2], psi: f64) -> [f64; 2] {
        let c = &self.cfg;
        // Every point of the frame, against the reference's thinned ones.
        self.cur_surfaces
            .build_fitted(&self.pts, psi, &every_point_fit(c));
        let g = c.surface_gate_m;
        let p = SurfaceParams {
            gates: surface_gates(g, c.surface_gate_min_m),
            iterations: 3,
            cauchy: c.dense_cauchy_m,
            min_points: 20,
            degeneracy_ratio: c.degeneracy_ratio,
            min_normal_cos: c.surface_normal_gate_deg.to_radians().cos(),
            min_gain: c.surface_min_gain,
        };
        refine_on_surfaces(&self.cur_surfaces, &self.reference.surfaces, t_sol, &p).0
    }

    /// The predicted translation from the reference (the mean velocity over the frame).
    fn predict(&self, acc: [f64; 2], dt: f64) -> [f64; 2] {
        let v_mid = [
            self.vel[0] + 0.5 * acc[0] * dt,
            self.vel[1] + 0.5 * acc[1] * dt,
        ];
        let pred = [self.pos[0] + v_mid[0] * dt, self.pos[1] + v_mid[1] * dt];
        let r = &self.reference;
        [pred[0] - r.pos[0], pred[1] - r.pos[1]]
    }

    /// Steps 5-6: pair this frame's features with the reference's, the translation mode's kinds
    /// only.
    pub(super) fn associate(&mut self, t_pred: [f64; 2], gates: &Gates) {
        let r = &self.reference;
        self.point_matches.clear();
        self.line_matches.clear();
        if self.weights.mode != TranslationMode::Lines {
            self.assoc.points(
                &self.cur_points,
                &r.points,
                t_pred,
                gates,
                &mut self.point_matches,
            );
        }
        if self.weights.mode != TranslationMode::Points {
            self.assoc.lines(
                &self.cur_lines,
                &r.lines,
                t_pred,
                gates,
                &mut self.line_matches,
            );
        }
    }

    /// Step 7: weighted least squares over the matches.
    pub(super) fn solve(&self, t_pred: [f64; 2], gates: &Gates) -> odometry::Solution {
        let outlier = 0.5 * gates.point.min(gates.line_offset);
        odometry::solve(
            &self.point_matches,
            &self.line_matches,
            &self.weights,
            t_pred,
            outlier,
        )
    }

    /// The velocity filter's prediction under the tilt's acceleration, corrected by the frame's
    /// position along the directions its matches observed (`velocity.rs`).
    fn update_velocity(&mut self, new_pos: [f64; 2], acc: [f64; 2], dt: f64, sol: &Solution) {
        if self.on_ground() {
            // Resting: differenced positions are noise. A velocity kept from them would be
            // flown on at take-off, when the far end wall drops out of the tilted plane and the
            // corridor's axis follows the prediction alone.
            self.restart_motion(new_pos, [0.0; 2], 0.0);
            return;
        }
        if dt > 0.0 {
            self.velocity.predict(acc, dt);
            self.velocity.observe_frame(new_pos, sol.observed, sol.axis);
            self.vel = self.velocity.velocity();
        }
    }

    /// Start the motion state again at `pos` with `vel`, the position uncertain by `sigma`
    /// metres: at rest, after a restart, after a dead-reckoned gap.
    pub(super) fn restart_motion(&mut self, pos: [f64; 2], vel: [f64; 2], sigma: f64) {
        self.pos = pos;
        self.vel = vel;
        self.velocity.reset(pos, vel, sigma);
    }

    /// Keep the reference or make this frame the new one.
    pub(super) fn update_reference(&mut self, matched: (usize, usize), psi: f64) {
        if self.needs_new_reference(matched.0 + matched.1, psi) {
            let r = &mut self.reference;
            std::mem::swap(&mut r.points, &mut self.cur_points);
            std::mem::swap(&mut r.lines, &mut self.cur_lines);
            r.pos = self.pos;
            r.psi = psi;
            r.heading_var = self.heading_var;
            r.valid = true;
            if self.cfg.surface_refine {
                r.surfaces
                    .build_fitted(&self.pts, psi, &surface_fit(&self.cfg));
            }
        }
    }

    /// Horizontal acceleration in the map frame from the tilt: thrust along the body z axis
    /// with its vertical component holding the weight, less linear drag (`drag_per_s`).
    /// Zero when `tilt_acceleration` is off, and on the ground (`on_ground`).
    fn tilt_acceleration(&self, att: Attitude, psi: f64) -> [f64; 2] {
        self.tilt_acceleration_at(att, psi, self.vel)
    }

    /// As `tilt_acceleration`, with the drag of velocity `vel` (a dead-reckoned one).
    pub(super) fn tilt_acceleration_at(&self, att: Attitude, psi: f64, vel: [f64; 2]) -> [f64; 2] {
        // On the ground the airframe rests on its legs whatever its tilt; off it (from a few
        // centimetres up, not only once the floor filter acts) the tilt accelerates it: taking
        // off, a corridor's axis is unobserved (the far end wall drops out of the tilted plane)
        // and the vehicle already moves under the tilt.
        if !self.cfg.tilt_acceleration || self.on_ground() {
            return [0.0; 2];
        }
        crate::tilt::tilt_acceleration(att.roll, att.pitch, psi, vel, self.cfg.drag_per_s)
    }

    /// Keep this frame's position for the mean velocity a gap starts from.
    fn remember_position(&mut self) {
        let (Some(t), window) = (self.last_t, self.cfg.dead_reckon_velocity_window_s) else {
            return;
        };
        self.recent.push_back((t, self.pos));
        while self.recent.front().is_some_and(|&(t0, _)| t - t0 > window) {
            self.recent.pop_front();
        }
    }

    /// The velocity a gap starts from: the mean over the recent frames when they span at least
    /// half the window, the filtered one otherwise (and on the ground: at rest).
    pub(super) fn coast_start_velocity(&self) -> [f64; 2] {
        let window = self.cfg.dead_reckon_velocity_window_s;
        match (self.recent.front(), self.recent.back()) {
            (Some(&(t0, p0)), Some(&(t1, p1))) if !self.on_ground() && t1 - t0 >= 0.5 * window => {
                let dt = t1 - t0;
                [(p1[0] - p0[0]) / dt, (p1[1] - p0[1]) / dt]
            }
            _ => self.vel,
        }
    }

    /// Below `liftoff_height_m` by the last height measured (the vertical scanner may lose the
    /// floor for a few frames as the vehicle lifts off).
    pub(super) fn on_ground(&self) -> bool {
        self.z < self.cfg.liftoff_height_m
    }

    /// Keyframe policy (docs/METHOD.md step 7, beyond the paper): keep the reference while it still
    /// matches well and the vehicle is near it, so per-frame errors do not add up. A frame with
    /// nothing usable never becomes the reference (the next frame would have nothing to match),
    /// and too few matches only replace it when this frame offers more (a corridor's two walls
    /// are all there is).
    fn needs_new_reference(&self, matches: usize, psi: f64) -> bool {
        let r = &self.reference;
        if !r.valid {
            return true;
        }
        let available = self.usable_features();
        if available == 0 {
            return false;
        }
        if !self.cfg.keyframes {
            return true;
        }
        let moved = (self.pos[0] - r.pos[0]).hypot(self.pos[1] - r.pos[1]);
        let far = moved > self.cfg.keyframe_max_distance_m
            || wrap_pi(psi - r.psi).abs() > self.cfg.keyframe_max_turn_deg.to_radians();
        // Beyond the paper: a frame whose every point was aligned with the reference says by
        // how many of them paired whether the reference still explains its scan; its
        // features' count says less (a cluttered room's frame shares one or two).
        if self.aligned_share >= self.cfg.keyframe_aligned_share {
            return far;
        }
        // A wall direction this frame sees and the reference lacks (a corridor's end wall back
        // in the plane after the tilt of an acceleration): without a new reference the axis it
        // observes stays on the prediction until the vehicle has moved on.
        let new_direction = self
            .cur_lines
            .iter()
            .any(|l| r.lines.iter().all(|m| m.class != l.class));
        new_direction || (matches < self.cfg.keyframe_min_matches && available > matches) || far
    }

    /// Features of this frame that the translation mode can match.
    fn usable_features(&self) -> usize {
        let points = match self.weights.mode {
            TranslationMode::Lines => 0,
            _ => self.cur_points.iter().filter(|p| !p.occluded).count(),
        };
        let lines = match self.weights.mode {
            TranslationMode::Points => 0,
            _ => self.cur_lines.len(),
        };
        points + lines
    }
}

/// Four gates from `first` down to `last` (metres), each the same ratio narrower.
pub(super) fn surface_gates(first: f64, last: f64) -> [f64; 4] {
    let r = (last.min(first) / first).powf(1.0 / 3.0);
    [first, first * r, first * r * r, last.min(first)]
}

/// As `surface_fit`, every point kept: a frame's own points, aligned against a reference's.
pub(super) fn every_point_fit(c: &Config) -> FitParams {
    FitParams {
        spacing: 0.0,
        ..surface_fit(c)
    }
}

/// How the surface refinement fits the surfaces of a scan.
fn surface_fit(c: &Config) -> FitParams {
    FitParams {
        radius: c.surface_normal_radius_m,
        straightness: c.surface_straightness,
        spacing: c.surface_spacing_m,
    }
}

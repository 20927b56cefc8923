//! Step 4 refined without a gyro (beyond the paper): the heading moved towards the rotation
//! that puts the frame's points on the reference's surfaces (`align.rs`), the translation
//! moved with it.

use super::{position, Attitude, Localizer};
use crate::align::{align_on_surfaces, AlignParams};

impl Localizer {
    /// The frame's heading after weighing step 4's `psi` against the alignment with the
    /// reference's surfaces; `psi` itself where there is a gyro, no reference, or no alignment.
    /// A heading moved here is the tracker's from now on, and the position moves with it.
    pub(super) fn turn_on_reference(&mut self, att: Attitude, psi: f64, refined: bool) -> f64 {
        self.aligned_share = 0.0;
        let c = &self.cfg;
        let wanted = c.keyframe_turn && c.keyframes && c.surface_refine && c.heading_belief;
        if !wanted || self.gyro_rate(att).is_some() {
            return psi;
        }
        let grid_var = self.heading.belief_sigma().powi(2);
        self.heading_var = grid_var;
        let r = &self.reference;
        if !r.valid || r.surfaces.is_empty() {
            return psi;
        }
        if !refined {
            self.cur_surfaces
                .build_fitted(&self.pts, psi, &position::every_point_fit(c));
        }
        let p = AlignParams {
            gates: position::surface_gates(c.surface_gate_m, c.surface_gate_min_m),
            iterations: 3,
            cauchy: c.dense_cauchy_m,
            min_points: 20,
            min_normal_cos: c.surface_normal_gate_deg.to_radians().cos(),
            max_turn: c.keyframe_turn_max_deg.to_radians(),
        };
        let t = [self.pos[0] - r.pos[0], self.pos[1] - r.pos[1]];
        let res = align_on_surfaces(&self.cur_surfaces, &r.surfaces, t, &p);
        let Some(a) = res else {
            return psi;
        };
        self.aligned_share = a.paired as f64 / self.cur_surfaces.len().max(1) as f64;
        // A Kalman update of the heading: step 4's (the belief's spread) against the
        // reference's carried on by the alignment.
        let sigma = a.sigma.max(c.keyframe_turn_sigma_deg.to_radians());
        let chain_var = r.heading_var + sigma * sigma;
        let w = grid_var / (grid_var + chain_var);
        self.heading_var = w * chain_var;
        let u = w * a.turn;
        if a.gain >= c.keyframe_turn_min_gain {
            // The alignment's translation goes with its whole turn; with a share of it taken,
            // the translation that goes with the heading taken.
            let v = a.turn - u;
            self.pos[0] = r.pos[0] + a.t[0] - v * a.shift_per_turn[0];
            self.pos[1] = r.pos[1] + a.t[1] - v * a.shift_per_turn[1];
        } else {
            // An alignment that puts fewer of the scan's points on the reference's surfaces
            // than the features did found no better translation. The feature solution stays,
            // moved with the heading taken.
            self.pos[0] += u * a.shift_per_turn[0];
            self.pos[1] += u * a.shift_per_turn[1];
        }
        self.heading.turn_by(u);
        self.heading.psi()
    }
}

//! The consensus around a gyro prediction (beyond the paper's step 4, docs/METHOD_NOTES.md):
//! only lines within a gate of the predicted heading choose the grid, and a consensus outside
//! the gate overrules the gyro only on the evidence that the vehicle really turned.

use super::{consensus_with_support, refine, HeadingTracker, HeadingUpdate, GATED_MIN_SHARE};
use crate::lines::Line;
use crate::modop::{paper_mod, wrap_pi};

impl HeadingTracker {
    /// As `update`, with only the lines within `max_step` (radians) of the prediction voting.
    /// With a gyro prediction the rotation left to find is a fraction of a degree; a line far
    /// from it is no wall (a tilted scan plane meeting a ceiling, a floor or a table top draws
    /// a long straight line across the heading) and must not pull the consensus its way.
    /// The first frame is never gated: it defines the map frame.
    pub fn update_within(
        &mut self,
        lines: &mut [Line],
        prediction: f64,
        max_step: f64,
    ) -> HeadingUpdate {
        self.update_witnessed(lines, prediction, max_step, None)
    }

    /// As `update_within`, with a second opinion on the rotation: `witness` is the heading the
    /// turn read from the scans implies (`turn`), None when it found none. A consensus outside
    /// the gate overrules the gyro only where the witness puts the heading too, or where more
    /// lines carry it than the gate's (`overrules`).
    pub fn update_witnessed(
        &mut self,
        lines: &mut [Line],
        prediction: f64,
        max_step: f64,
        witness: Option<f64>,
    ) -> HeadingUpdate {
        let max_step = if self.initialized {
            max_step
        } else {
            f64::INFINITY
        };
        let prev = self.psi;
        let pred = if self.initialized {
            wrap_pi(prev + prediction)
        } else {
            0.0
        };
        self.collect_votes(lines, pred);
        // The correction the witness asks for, on the votes' scale.
        let asked = witness.map(|w| wrap_pi(pred - w));
        let Some((c, used, _)) = self.choose(max_step, asked) else {
            return self.coast(lines, pred, prev);
        };
        self.accept(lines, pred - c, prev, used, true)
    }

    /// The consensus of the votes: correction, lines used, support. `asked` is the correction
    /// the scans' turn implies, if any.
    fn choose(&mut self, max_step: f64, asked: Option<f64>) -> Option<(f64, usize, f64)> {
        let all = consensus_with_support(&self.votes, self.alpha, self.outlier);
        // The consensus of the lines near the prediction wins unless it is a minor one: a
        // gyro that reads nothing while the vehicle turns (or a stale one) must not freeze
        // the heading, so a much stronger consensus elsewhere still counts.
        if !max_step.is_finite() {
            return all;
        }
        self.gated.clear();
        self.gated
            .extend(self.votes.iter().filter(|(r, _)| r.abs() <= max_step));
        let gated = consensus_with_support(&self.gated, self.alpha, self.outlier)
            .map(|g| self.near_unless_overruled(g, asked));
        match (gated, all) {
            // The gate picks the mode; every line near it refines it (a gate cutting
            // through the walls' spread would bias the mean).
            (Some(g), Some(a)) if !self.overrules(Some(g), a, asked, max_step) => {
                let (c, used) = refine(&self.votes, g.0, self.alpha, self.outlier);
                Some((c, used, g.2))
            }
            // Nothing near the prediction and nothing to overrule it: coast on the gyro.
            (None, Some(a)) if !self.overrules(None, a, asked, max_step) => None,
            (_, a) => a,
        }
    }

    /// The gate's strongest mode `g`, or, when that lies beyond the outlier tolerance of the
    /// prediction, the mode of the lines within it unless `g` overrules those by the same rule
    /// as a mode outside the gate (`overrules`, the witness within the tolerance): through a
    /// glass wall the tilted plane meets the floor or the ceiling in lines that can fall inside
    /// the gate too (two parallel ones 6 degrees off the walls with twice their information in
    /// a fuzz flight).
    fn near_unless_overruled(&self, g: (f64, usize, f64), asked: Option<f64>) -> (f64, usize, f64) {
        if g.0.abs() <= self.outlier {
            return g;
        }
        let near: Vec<(f64, f64)> = self
            .gated
            .iter()
            .filter(|(r, _)| r.abs() <= self.outlier)
            .copied()
            .collect();
        match consensus_with_support(&near, self.alpha, self.outlier) {
            Some(n) if !self.overrules(Some(n), g, asked, self.outlier) => n,
            _ => g,
        }
    }

    /// Whether the strongest consensus `a` overrules the gate's `g` (None: the gate holds no
    /// line): it is much stronger, and either the scans' turn puts the heading there too or
    /// more lines than the gate's carry it. Walls that all moved (a silent gyro, a vehicle
    /// turned at once, a heading wrong since a bad frame) are several lines; one long line that
    /// is no wall (a tilted plane meeting the ceiling through glass) is one, and the turn read
    /// from the scans cannot pair it, since it moves with the tilt.
    fn overrules(
        &self,
        g: Option<(f64, usize, f64)>,
        a: (f64, usize, f64),
        asked: Option<f64>,
        max_step: f64,
    ) -> bool {
        let (g_lines, g_support) = g.map_or((0, 0.0), |g| (g.1, g.2));
        if g_support >= GATED_MIN_SHARE * a.2 {
            return false;
        }
        let confirmed = asked.is_none_or(|w| paper_mod(a.0 - w, self.alpha).abs() <= max_step);
        confirmed || (a.1 >= 2 && a.1 > g_lines)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::HeadingWeight;
    use std::f64::consts::FRAC_PI_2;

    /// A line at body direction `dir` of `n` points.
    fn line(dir: f64, length: f64, n: usize) -> Line {
        Line {
            a: dir + FRAC_PI_2,
            length,
            start: 0,
            end: n,
            ..Line::default()
        }
    }

    /// The small room of `fixtures/scenarios/small_room.toml` as it was at
    /// t = 4.03 s: two walls of 1.7 and 1.85 m (north glass, south dark) and the tilted plane
    /// meeting the ceiling through the glass, 10.9 m long 24 degrees off the walls and more
    /// than four times their information.
    fn room_with_ceiling_line(psi: f64) -> Vec<Line> {
        vec![
            line(-psi, 1.7, 287),
            line(FRAC_PI_2 - psi, 1.85, 353),
            line(24f64.to_radians() - psi, 10.9, 85),
        ]
    }

    #[test]
    fn one_line_outside_the_gate_never_overrules_the_gyro_walls_or_the_scans_turn_do() {
        let (alpha, gate) = (FRAC_PI_2, 6f64.to_radians());
        let mut t = HeadingTracker::with_weighting(
            alpha,
            4f64.to_radians(),
            0.4,
            HeadingWeight::Information,
        );
        t.update(&mut room_with_ceiling_line(0.0)[..2].to_vec(), 0.0);
        // Without a witness the heavier line outside the gate wins: the failure.
        let u = t
            .clone()
            .update_within(&mut room_with_ceiling_line(0.0), 0.0, gate);
        assert!((u.psi + 24f64.to_radians()).abs() < 1e-3, "{u:?}");
        // The scans' turn says the vehicle has not turned: the walls keep the heading.
        let u = t
            .clone()
            .update_witnessed(&mut room_with_ceiling_line(0.0), 0.0, gate, Some(0.0));
        assert!(u.ok && u.psi.abs() < 1e-3 && u.lines_used == 2, "{u:?}");
        // Turned by 20 degrees at once, the gyro silent: the walls are all outside the gate
        // and the scans' turn confirms them.
        let turn = 20f64.to_radians();
        let mut walls = room_with_ceiling_line(turn)[..2].to_vec();
        walls.push(line(3f64.to_radians(), 0.5, 20)); // clutter within the gate
        let u = t
            .clone()
            .update_witnessed(&mut walls, 0.0, gate, Some(turn));
        assert!(u.ok && (u.psi - turn).abs() < 1e-3, "{u:?}");
        // Unconfirmed, two walls still outweigh one line in the gate (a heading gone wrong
        // comes back to the walls) ...
        let u = t.clone().update_witnessed(&mut walls, 0.0, gate, Some(0.0));
        assert!(u.ok && (u.psi - turn).abs() < 1e-3, "{u:?}");
        // ... but one line alone outside the gate never does: the heading coasts on the gyro,
        // or keeps the lines within the gate.
        let mut far = vec![line(20f64.to_radians(), 10.9, 85)];
        let u = t.clone().update_witnessed(&mut far, 0.0, gate, Some(0.0));
        assert!(!u.ok && u.psi.abs() < 1e-9, "{u:?}");
        far.push(line(3f64.to_radians(), 0.5, 20));
        let u = t.update_witnessed(&mut far, 0.0, gate, Some(0.0));
        assert!(u.ok && (u.psi + 3f64.to_radians()).abs() < 1e-3, "{u:?}");
    }

    /// The fuzz flight kept as `fixtures/scenarios/fuzz/glass_far_lines.toml` at t = 5.81 s:
    /// through glass the tilted plane met the ceiling in two parallel lines 5.9 degrees off
    /// the walls, inside the 6 degree gate, with twice the walls' information.
    #[test]
    fn far_lines_inside_the_gate_do_not_outvote_the_walls_near_the_prediction() {
        let (alpha, gate) = (FRAC_PI_2 / 2.0, 6f64.to_radians());
        let mut t = HeadingTracker::with_weighting(
            alpha,
            4f64.to_radians(),
            0.4,
            HeadingWeight::Information,
        );
        let walls = || {
            vec![
                line(0.0, 2.65, 346),
                line(-alpha, 0.89, 34),
                line(2.0 * alpha, 0.59, 53),
            ]
        };
        t.update(&mut walls(), 0.0);
        let mut lines = walls();
        let off = -5.9f64.to_radians();
        lines.push(line(off, 8.26, 75));
        lines.push(line(off + alpha, 3.9, 27));
        let u = t.clone().update_within(&mut lines.clone(), 0.0, gate);
        assert!(u.ok && u.psi.abs() < 0.2f64.to_radians(), "{u:?}");
        assert_eq!(u.lines_used, 3);
        // A turn of that size the gyro missed moves every wall: they follow it.
        let mut turned: Vec<Line> = walls()
            .iter()
            .map(|l| line(l.direction() + off, l.length, l.end))
            .collect();
        let u = t.update_within(&mut turned, 0.0, gate);
        assert!(u.ok && (u.psi + off).abs() < 0.2f64.to_radians(), "{u:?}");
    }
}

//! The turn since the previous frame, read from the scans themselves (beyond the paper): the
//! rotation prediction of step 4 when the autopilot has no gyro.
//!
//! The grid residual knows the heading only modulo alpha and cannot tell a wall from a piece of
//! furniture that happens to be long and straight: a single scan of a cluttered office can put
//! its strongest consensus 10 to 30 degrees off. The previous frame saw the same furniture and
//! the same walls, so pairing this frame's lines with the previous frame's, whatever their
//! direction, measures the turn between the two frames without either ambiguity. Each pair of
//! lines proposes the turn that makes them parallel; it counts only where that turn also puts
//! the line where the other was (its offset along the other's normal within a gate after the
//! predicted translation, their extents overlapping). The turn with the most supporting length
//! wins. The grid consensus then refines the heading around it (gated as with a gyro), so the
//! walls keep the heading absolute and nothing drifts while walls are in view.

use super::{consensus_with_support, shape_sigma};
use crate::lines::Line;
use crate::modop::{paper_mod, wrap_pi};
use std::f64::consts::{PI, TAU};

/// A line of the previous frame in map orientation, relative to that frame's vehicle position.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TurnLine {
    /// Direction in the map, radians (a line has no sense: modulo pi).
    dir: f64,
    /// Unit normal of that direction.
    n: [f64; 2],
    /// Offset `n . x` of the line.
    d: f64,
    /// Extent along the tangent `(-n_y, n_x)`.
    s0: f64,
    s1: f64,
    length: f64,
    /// Standard deviation of its direction (`shape_sigma`), radians.
    sigma: f64,
}

/// How the turn is searched, radians and metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnParams {
    /// Largest turn between two frames that is looked for.
    pub max_turn: f64,
    /// Pairs whose proposed turns differ by less than this support one another.
    pub tol: f64,
    /// A pair counts when the line lands within this of the other's offset, metres ...
    pub offset_gate: f64,
    /// ... and their extents overlap by at least this (negative: a gap allowed), metres.
    pub min_overlap: f64,
    /// Lines shorter than this take no part, metres.
    pub min_line: f64,
}

/// The turn found: the heading it implies for this frame and its support.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Turn {
    /// Heading of this frame in the map frame: the previous frame's heading plus the turn.
    pub psi: f64,
    /// Standard deviation of the turn, radians: the pairs' direction noise, combined.
    pub sigma: f64,
    /// Supporting length of line pairs, metres.
    pub support: f64,
    /// Line pairs that agreed.
    pub pairs: usize,
}

/// The previous frame's lines and the votes of this frame's pairs with them.
#[derive(Debug, Clone, Default)]
pub struct TurnTracker {
    prev: Vec<TurnLine>,
    prev_psi: f64,
    valid: bool,
    votes: Vec<(f64, f64)>,
    /// Variance of each vote's turn, radians squared.
    variances: Vec<f64>,
}

fn rot(psi: f64, p: [f64; 2]) -> [f64; 2] {
    let (s, c) = psi.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

fn to_turn_line(l: &Line, psi: f64) -> TurnLine {
    let (q0, q1) = (rot(psi, l.p0), rot(psi, l.p1));
    let dir = (q1[1] - q0[1]).atan2(q1[0] - q0[0]);
    let n = [-dir.sin(), dir.cos()];
    let (t0, t1) = (-n[1] * q0[0] + n[0] * q0[1], -n[1] * q1[0] + n[0] * q1[1]);
    TurnLine {
        dir,
        n,
        d: n[0] * 0.5 * (q0[0] + q1[0]) + n[1] * 0.5 * (q0[1] + q1[1]),
        s0: t0.min(t1),
        s1: t0.max(t1),
        length: l.length,
        sigma: shape_sigma(l),
    }
}

impl TurnTracker {
    /// Keep this frame's lines, at its final heading `psi`, for the next frame.
    pub fn remember(&mut self, lines: &[Line], psi: f64, min_line: f64) {
        self.prev.clear();
        self.prev.extend(
            lines
                .iter()
                .filter(|l| l.length >= min_line)
                .map(|l| to_turn_line(l, psi)),
        );
        self.prev_psi = psi;
        self.valid = true;
    }

    /// Forget the previous frame (after a gap its scene is no guide to this one).
    pub fn reset(&mut self) {
        self.valid = false;
        self.prev.clear();
    }

    /// The turn from the previous frame to `lines` (body frame, level), the vehicle having moved
    /// by `t_pred` (map axes) since; None without a previous frame or an agreeing pair.
    pub fn estimate(&mut self, lines: &[Line], t_pred: [f64; 2], p: &TurnParams) -> Option<Turn> {
        if !self.valid {
            return None;
        }
        self.votes.clear();
        self.variances.clear();
        for l in lines.iter().filter(|l| l.length >= p.min_line) {
            let b = (l.p1[1] - l.p0[1]).atan2(l.p1[0] - l.p0[0]);
            for r in &self.prev {
                let turn = paper_mod(r.dir - (self.prev_psi + b), PI);
                if turn.abs() > p.max_turn {
                    continue;
                }
                let c = to_turn_line(l, self.prev_psi + turn);
                let shift = r.n[0] * t_pred[0] + r.n[1] * t_pred[1];
                // Same sense or opposite: the offset of the line through c's points.
                let along = -r.n[1] * t_pred[0] + r.n[0] * t_pred[1];
                let same = c.n[0] * r.n[0] + c.n[1] * r.n[1] > 0.0;
                let (d, s0, s1) = if same {
                    (c.d, c.s0, c.s1)
                } else {
                    (-c.d, -c.s1, -c.s0)
                };
                let overlap = (s1 + along).min(r.s1) - (s0 + along).max(r.s0);
                if (d + shift - r.d).abs() < p.offset_gate && overlap >= p.min_overlap {
                    self.votes.push((turn, l.length.min(r.length)));
                    self.variances.push(c.sigma * c.sigma + r.sigma * r.sigma);
                }
            }
        }
        let (mode, pairs, support) = consensus_with_support(&self.votes, TAU, p.tol)?;
        // The pairs of the mode, each weighted by the inverse of its variance.
        let (mut sw, mut swt) = (0.0, 0.0);
        for (&(t, _), &var) in self.votes.iter().zip(&self.variances) {
            if (t - mode).abs() < p.tol {
                sw += 1.0 / var;
                swt += (t - mode) / var;
            }
        }
        let turn = mode + swt / sw;
        Some(Turn {
            psi: wrap_pi(self.prev_psi + turn),
            sigma: sw.recip().sqrt(),
            support,
            pairs,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    /// A segment from `p0` to `p1` (body frame) as the line fit gives it.
    fn seg(p0: [f64; 2], p1: [f64; 2]) -> Line {
        let dir = (p1[1] - p0[1]).atan2(p1[0] - p0[0]);
        let a = dir + FRAC_PI_2;
        let d = p0[0] * a.cos() + p0[1] * a.sin();
        let (a, d) = if d < 0.0 { (a + PI, -d) } else { (a, d) };
        Line {
            a: wrap_pi(a),
            d,
            p0,
            p1,
            length: (p1[0] - p0[0]).hypot(p1[1] - p0[1]),
            rms: 0.01,
            end: 40,
            ..Line::default()
        }
    }

    /// World segments seen from a vehicle at `pos` with heading `psi`.
    fn seen(world: &[[[f64; 2]; 2]], pos: [f64; 2], psi: f64) -> Vec<Line> {
        let body = |p: [f64; 2]| rot(-psi, [p[0] - pos[0], p[1] - pos[1]]);
        world.iter().map(|&[a, b]| seg(body(a), body(b))).collect()
    }

    fn params() -> TurnParams {
        TurnParams {
            max_turn: 45f64.to_radians(),
            tol: 4f64.to_radians(),
            offset_gate: 0.5,
            min_overlap: 0.1,
            min_line: 0.4,
        }
    }

    /// A room's walls and a desk set 16 degrees off them, longer than any wall piece in view.
    fn cluttered_room() -> Vec<[[f64; 2]; 2]> {
        let desk = 16f64.to_radians();
        vec![
            [[4.0, -1.5], [4.0, 0.2]],
            [[1.0, 2.0], [2.0, 2.0]],
            [[-0.5, -2.0], [0.6, -2.0]],
            [
                [1.5, -0.5],
                [1.5 + 2.5 * desk.cos(), -0.5 + 2.5 * desk.sin()],
            ],
        ]
    }

    #[test]
    fn finds_the_turn_beyond_the_grid_and_the_furniture() {
        let world = cluttered_room();
        let mut t = TurnTracker::default();
        t.remember(&seen(&world, [0.0, 0.0], 0.0), 0.0, 0.4);
        // Turned by 25 degrees (more than a wall-to-desk angle) and moved 10 cm.
        let turn = 25f64.to_radians();
        let now = seen(&world, [0.1, 0.0], turn);
        let got = t.estimate(&now, [0.1, 0.0], &params()).expect("a turn");
        assert!((got.psi - turn).abs() < 1e-6, "{got:?}");
        assert_eq!(got.pairs, 4, "every line pairs with itself");
        assert!(got.sigma > 0.0 && got.sigma < 1f64.to_radians(), "{got:?}");
    }

    #[test]
    fn a_pair_must_land_where_the_line_was() {
        let world = [[[4.0, -1.0], [4.0, 1.0]], [[1.0, 2.0], [3.0, 2.0]]];
        let mut t = TurnTracker::default();
        t.remember(&seen(&world, [0.0, 0.0], 0.0), 0.0, 0.4);
        let now = seen(&world, [0.1, 0.0], 0.05);
        assert!(t.estimate(&now, [0.1, 0.0], &params()).is_some());
        // Predicted a metre off along both axes: neither wall lands where it was.
        assert_eq!(t.estimate(&now, [1.1, 1.0], &params()), None);
        t.reset();
        assert_eq!(
            t.estimate(&now, [0.1, 0.0], &params()),
            None,
            "nothing to pair with"
        );
    }
}

//! The turn since the previous frame from every point of both scans (beyond the paper): what
//! replaces the line pairs' turn (`turn.rs`) where that rests on a single pair or is unsure.
//!
//! One pair of lines is no consensus. In clutter the only long segments are often fits across
//! two surfaces (a desk's edge and the wall behind it, a chair against a shelf), whose fitted
//! direction swings by 10 degrees or more from one scan to the next as the segmentation's ends
//! move; a lone pair of them proposes such a swing as the turn. The points themselves do not
//! swing: aligning this scan's points with the previous scan's (rotation and translation, each
//! point against the surface through its nearest previous point within a shrinking gate, from a
//! few starting turns) measures the turn from all the structure in view, whatever lines it
//! forms.

use super::Turn;
use crate::modop::wrap_pi;
use crate::scan::BeamPoint;
use crate::surfaces::{rot, Surfaces};

/// Gates of the alignment's iterations, metres: wide enough to catch a start a few degrees
/// off, narrow at the end so that only points of the same surface pull.
const GATES_M: [f64; 5] = [0.5, 0.3, 0.2, 0.15, 0.1];

/// Iterations at each gate at most; fewer once a step moves the points by under `STEP_M`.
const ITERATIONS: usize = 6;
const STEP_M: f64 = 1e-3;

/// Starts closer than this (radians, one degree) are one.
const SAME_START: f64 = 0.017_453_292_519_943_295;

/// Every this many of the frame's points are aligned: neighbours 0.5 degrees apart add little.
const STRIDE: usize = 2;

/// Fewer points matched within the last gate than this share of those aligned: no turn.
const MIN_INLIER_SHARE: f64 = 0.3;

/// The previous frame's points in map orientation, relative to its vehicle position.
#[derive(Debug, Clone, Default)]
pub struct PointTurn {
    /// The previous frame's points and their surfaces.
    prev: Surfaces,
    prev_psi: f64,
    valid: bool,
    /// Scratch: the pairs of one iteration.
    pairs: Vec<Pair>,
}

/// This frame's point (body frame), the previous frame's nearest one, its surface's normal.
type Pair = ([f64; 2], [f64; 2], [f64; 2]);

/// One alignment's result: heading, points within the last gate, their mean squared distance.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Fit {
    psi: f64,
    inliers: usize,
    mse: f64,
}

impl PointTurn {
    /// Keep this frame's points (body frame, level) at its final heading `psi`.
    pub fn remember(&mut self, points: &[BeamPoint], psi: f64) {
        self.prev.build(points, psi);
        self.prev_psi = psi;
        self.valid = !self.prev.is_empty();
    }

    /// No previous frame to turn from (it was not kept).
    pub fn forget(&mut self) {
        self.valid = false;
    }

    /// The turn from the previous frame to `points` (body frame, level), the vehicle having
    /// moved by `t_pred` (map axes), starting from each of `starts` (turns, radians); the
    /// alignment that matches the most points wins. None without a previous frame or when too
    /// few points match.
    pub fn estimate(
        &mut self,
        points: &[BeamPoint],
        t_pred: [f64; 2],
        starts: &[f64],
    ) -> Option<Turn> {
        if !self.valid || points.is_empty() {
            return None;
        }
        let mut best: Option<Fit> = None;
        for (k, &s) in starts.iter().enumerate() {
            // A start within a degree of an earlier one ends where that one did.
            if starts[..k]
                .iter()
                .any(|&e| wrap_pi(e - s).abs() < SAME_START)
            {
                continue;
            }
            let f = self.align(points, self.prev_psi + s, t_pred);
            if best.is_none_or(|b| (f.inliers, -f.mse) > (b.inliers, -b.mse)) {
                best = Some(f);
            }
        }
        let best = best?;
        let aligned = points.len().div_ceil(STRIDE);
        if (best.inliers as f64) < MIN_INLIER_SHARE * aligned as f64 {
            return None;
        }
        Some(Turn {
            psi: wrap_pi(best.psi),
            // The alignment's own spread is that of the points' noise over the scan's extent,
            // far below the turn's floor (`turn_sigma_deg`), which the caller adds.
            sigma: 0.0,
            // No line pairs carry it.
            support: 0.0,
            pairs: 0,
        })
    }

    /// Rigid alignment of `points` onto the previous frame's, from heading `psi` and
    /// translation `t`.
    fn align(&mut self, points: &[BeamPoint], mut psi: f64, mut t: [f64; 2]) -> Fit {
        let mut fit = Fit {
            psi,
            inliers: 0,
            mse: f64::INFINITY,
        };
        for gate in GATES_M {
            for _ in 0..ITERATIONS {
                fit = self.pair_up(points, psi, t, gate);
                if self.pairs.len() < 3 {
                    return fit;
                }
                let Some((psi1, t1)) = point_to_line_step(&self.pairs, psi, t) else {
                    return fit;
                };
                // How far the step moves a point 3 m out: rotation and translation together.
                let step = 3.0 * wrap_pi(psi1 - psi).abs() + (t1[0] - t[0]).hypot(t1[1] - t[1]);
                (psi, t) = (psi1, t1);
                if step < STEP_M {
                    break;
                }
            }
        }
        // The heading after the last step (its pairs are those counted).
        Fit { psi, ..fit }
    }

    /// Pair every point, moved by `psi` and `t`, with its nearest previous point within
    /// `gate` (`self.pairs`); the fit as it stands.
    fn pair_up(&mut self, points: &[BeamPoint], psi: f64, t: [f64; 2], gate: f64) -> Fit {
        self.pairs.clear();
        let mut sq = 0.0;
        for b in points.iter().step_by(STRIDE) {
            let x = rot(psi, b.p);
            if let Some((d2, q, n)) = self.prev.nearest([x[0] + t[0], x[1] + t[1]], gate) {
                self.pairs.push((b.p, q, n));
                sq += d2;
            }
        }
        Fit {
            psi,
            inliers: self.pairs.len(),
            mse: sq / self.pairs.len().max(1) as f64,
        }
    }
}

/// One Gauss-Newton step of the point-to-line alignment: the heading and translation that
/// bring each point, moved by `psi` and `t`, onto its pair's surface in the least-squares
/// sense (sliding along a surface costs nothing, so walls do not hold the fit back). None when
/// the pairs leave the rotation or a direction unobserved.
fn point_to_line_step(pairs: &[Pair], psi: f64, t: [f64; 2]) -> Option<(f64, [f64; 2])> {
    let (mut a, mut g) = ([[0.0; 3]; 3], [0.0; 3]);
    for (p, q, n) in pairs {
        let x = rot(psi, *p);
        let r = n[0] * (x[0] + t[0] - q[0]) + n[1] * (x[1] + t[1] - q[1]);
        // d r / d (psi, tx, ty)
        let j = [n[1] * x[0] - n[0] * x[1], n[0], n[1]];
        for (row, jr) in a.iter_mut().zip(j) {
            for (v, jc) in row.iter_mut().zip(j) {
                *v += jr * jc;
            }
        }
        for (gv, jr) in g.iter_mut().zip(j) {
            *gv -= jr * r;
        }
    }
    let d = solve3(&a, &g)?;
    Some((psi + d[0], [t[0] + d[1], t[1] + d[2]]))
}

/// `a x = b` for a 3x3 `a` by Cramer's rule; None when `a` is near singular.
fn solve3(a: &[[f64; 3]; 3], b: &[f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let (d, scale) = (det(a), a[0][0] * a[1][1] * a[2][2]);
    if !(scale > 0.0 && d.abs() > 1e-9 * scale) {
        return None;
    }
    let mut x = [0.0; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut m = *a;
        for (row, bv) in m.iter_mut().zip(b) {
            row[k] = *bv;
        }
        *xk = det(&m) / d;
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points along a few walls and a box, in scan order, seen from `pos` at heading `psi`
    /// (body frame).
    fn scene(pos: [f64; 2], psi: f64) -> Vec<BeamPoint> {
        let along = |a: [f64; 2], b: [f64; 2], n: usize| {
            (0..n).map(move |k| {
                let s = k as f64 / n as f64;
                [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
            })
        };
        let world: Vec<[f64; 2]> = along([1.5, -1.5], [1.5, -1.0], 10) // a box's two faces
            .chain(along([1.5, -1.0], [2.0, -1.0], 10))
            .chain(along([3.0, -1.5], [3.0, 1.5], 60)) // a wall ahead
            .chain(along([3.0, 2.0], [0.0, 2.0], 60)) // a wall to the left
            .collect();
        world
            .iter()
            .enumerate()
            .map(|(index, w)| {
                let p = rot(-psi, [w[0] - pos[0], w[1] - pos[1]]);
                BeamPoint {
                    p,
                    range: p[0].hypot(p[1]),
                    index,
                }
            })
            .collect()
    }

    #[test]
    fn finds_the_turn_from_a_start_several_degrees_off() {
        let mut t = PointTurn::default();
        t.remember(&scene([0.0, 0.0], 0.0), 0.0);
        let turn = 7f64.to_radians();
        let now = scene([0.1, 0.05], turn);
        // A lone line pair said -10 degrees; a start at no turn finds the true one.
        let got = t
            .estimate(&now, [0.1, 0.0], &[-10f64.to_radians(), 0.0])
            .expect("a turn");
        assert!(
            (got.psi - turn).abs() < 0.2f64.to_radians(),
            "{}",
            got.psi.to_degrees()
        );
        t.remember(&[], 0.0);
        assert_eq!(
            t.estimate(&now, [0.0; 2], &[0.0]),
            None,
            "nothing to align with"
        );
    }
}

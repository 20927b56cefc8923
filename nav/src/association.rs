//! Steps 5 and 6 (docs/METHOD.md section 5): association of this frame's features with the
//! reference frame's (the previous frame, or the keyframe).
//!
//! Both frames are rotated into map orientation by their headings but not translated: each is
//! relative to its own vehicle position. The predicted displacement `t_pred` (from the velocity)
//! shifts the current features before gating, so a keyframe some decimetres back still matches.
//! Points pair mutual nearest neighbours of the same kind, never occlusion edges. Lines are
//! classed by their map normal (a multiple of alpha) and pair by offset along the class's exact
//! grid normal where their extents overlap; each gives a 1-D displacement along that normal.

use crate::lines::{FeatureKind, Line, PointFeature};
use crate::modop::paper_mod;
use std::f64::consts::PI;

/// A point feature in map orientation, relative to its frame's vehicle position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPoint {
    pub p: [f64; 2],
    pub kind: FeatureKind,
    pub range: f64,
    pub occluded: bool,
}

/// A grid line in map orientation, relative to its frame's vehicle position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapLine {
    /// Grid class: the normal is `class * alpha` (unoriented: classes cover [0, pi)).
    pub class: usize,
    /// Exact grid normal of the class.
    pub n: [f64; 2],
    /// Signed offset `n . x` of the line's midpoint.
    pub d: f64,
    /// Extent along the tangent `(-n_y, n_x)`.
    pub s0: f64,
    pub s1: f64,
    pub length: f64,
}

fn rot(psi: f64, p: [f64; 2]) -> [f64; 2] {
    let (s, c) = psi.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

/// Rotate point features by the heading into map orientation.
pub fn to_map_points(feats: &[PointFeature], psi: f64, out: &mut Vec<MapPoint>) {
    out.clear();
    out.extend(feats.iter().map(|f| MapPoint {
        p: rot(psi, f.p),
        kind: f.kind,
        range: f.range,
        occluded: f.occluded,
    }));
}

/// Class of a line off the alpha grid (`MapLine::class`): it pairs only with another such line
/// of nearly the same map direction, along its own normal.
pub const OFF_GRID: usize = usize::MAX;

/// Rotate the grid lines (`on_grid`) into map orientation and class them by normal.
/// Lines farther than `angle_gate` from their class's normal are left out, unless `off_grid`
/// (beyond the paper): then every line of at least `min_off_grid` metres off the grid is kept
/// with its own normal, as class `OFF_GRID`.
pub fn to_map_lines(
    lines: &[Line],
    psi: f64,
    alpha: f64,
    angle_gate: f64,
    off_grid: Option<f64>,
    out: &mut Vec<MapLine>,
) {
    out.clear();
    let classes = ((PI / alpha).round() as usize).max(1);
    for l in lines {
        let am = (l.a + psi).rem_euclid(PI);
        let k = (am / alpha).round();
        let on_class = l.on_grid && paper_mod(am - k * alpha, PI).abs() <= angle_gate;
        let (class, normal) = if on_class {
            let class = (k as usize) % classes;
            (class, class as f64 * alpha)
        } else if off_grid.is_some_and(|min| l.length >= min) {
            (OFF_GRID, l.a + psi)
        } else {
            continue;
        };
        let (s, c) = normal.sin_cos();
        let n = [c, s];
        let (q0, q1) = (rot(psi, l.p0), rot(psi, l.p1));
        let mid = [0.5 * (q0[0] + q1[0]), 0.5 * (q0[1] + q1[1])];
        let (t0, t1) = (-n[1] * q0[0] + n[0] * q0[1], -n[1] * q1[0] + n[0] * q1[1]);
        out.push(MapLine {
            class,
            n,
            d: n[0] * mid[0] + n[1] * mid[1],
            s0: t0.min(t1),
            s1: t0.max(t1),
            length: l.length,
        });
    }
}

/// `r` as seen along `c`'s normal sense: the same line with its normal (and so its offset and
/// tangent) flipped when the two point opposite ways (an off-grid line has no fixed sense).
fn along_sense(c: &MapLine, r: &MapLine) -> MapLine {
    if c.n[0] * r.n[0] + c.n[1] * r.n[1] >= 0.0 {
        return *r;
    }
    MapLine {
        n: [-r.n[0], -r.n[1]],
        d: -r.d,
        s0: -r.s1,
        s1: -r.s0,
        ..*r
    }
}

/// A point pair: the displacement it implies (current position minus reference position).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMatch {
    pub t: [f64; 2],
    /// Larger of the two ranges (the less precise one dominates).
    pub range: f64,
}

/// A line pair: `n . t = delta`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineMatch {
    pub n: [f64; 2],
    pub delta: f64,
    /// Shorter of the two lengths.
    pub length: f64,
}

/// Gates, in metres and radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gates {
    pub point: f64,
    pub line_offset: f64,
    pub line_overlap: f64,
    /// Off-grid lines pair only when their map normals agree within this, radians.
    pub line_angle: f64,
}

/// Reusable scratch for the mutual-nearest search (no allocation per frame once grown).
#[derive(Debug, Default, Clone)]
pub struct Associator {
    best_ref: Vec<Option<(usize, f64)>>,
    best_cur: Vec<Option<(usize, f64)>>,
}

fn better(slot: &mut Option<(usize, f64)>, idx: usize, cost: f64) {
    if slot.is_none_or(|(_, c)| cost < c) {
        *slot = Some((idx, cost));
    }
}

impl Associator {
    /// Mutual nearest point pairs within the gate, same kind, no occlusion edges.
    pub fn points(
        &mut self,
        cur: &[MapPoint],
        refp: &[MapPoint],
        t_pred: [f64; 2],
        g: &Gates,
        out: &mut Vec<PointMatch>,
    ) {
        out.clear();
        self.best_ref.clear();
        self.best_ref.resize(cur.len(), None);
        self.best_cur.clear();
        self.best_cur.resize(refp.len(), None);
        for (i, c) in cur.iter().enumerate().filter(|(_, c)| !c.occluded) {
            let pc = [c.p[0] + t_pred[0], c.p[1] + t_pred[1]];
            for (j, r) in refp
                .iter()
                .enumerate()
                .filter(|(_, r)| !r.occluded && r.kind == c.kind)
            {
                let dist = (pc[0] - r.p[0]).hypot(pc[1] - r.p[1]);
                if dist < g.point {
                    better(&mut self.best_ref[i], j, dist);
                    better(&mut self.best_cur[j], i, dist);
                }
            }
        }
        for (i, b) in self.best_ref.iter().enumerate() {
            if let Some((j, _)) = *b {
                if self.best_cur[j].map(|(k, _)| k) == Some(i) {
                    let (c, r) = (&cur[i], &refp[j]);
                    out.push(PointMatch {
                        t: [r.p[0] - c.p[0], r.p[1] - c.p[1]],
                        range: c.range.max(r.range),
                    });
                }
            }
        }
    }

    /// Mutual best line pairs of one class with close offsets and overlapping extents.
    pub fn lines(
        &mut self,
        cur: &[MapLine],
        refl: &[MapLine],
        t_pred: [f64; 2],
        g: &Gates,
        out: &mut Vec<LineMatch>,
    ) {
        out.clear();
        self.best_ref.clear();
        self.best_ref.resize(cur.len(), None);
        self.best_cur.clear();
        self.best_cur.resize(refl.len(), None);
        for (i, c) in cur.iter().enumerate() {
            let along = -c.n[1] * t_pred[0] + c.n[0] * t_pred[1];
            let dpred = c.d + c.n[0] * t_pred[0] + c.n[1] * t_pred[1];
            for (j, r) in refl.iter().enumerate().filter(|(_, r)| r.class == c.class) {
                let r = &along_sense(c, r);
                if c.class == OFF_GRID && c.n[0] * r.n[0] + c.n[1] * r.n[1] < g.line_angle.cos() {
                    continue;
                }
                let off = (dpred - r.d).abs();
                let overlap = (c.s1 + along).min(r.s1) - (c.s0 + along).max(r.s0);
                if off < g.line_offset && overlap >= g.line_overlap {
                    better(&mut self.best_ref[i], j, off);
                    better(&mut self.best_cur[j], i, off);
                }
            }
        }
        for (i, b) in self.best_ref.iter().enumerate() {
            if let Some((j, _)) = *b {
                if self.best_cur[j].map(|(k, _)| k) == Some(i) {
                    let (c, r) = (&cur[i], &along_sense(&cur[i], &refl[j]));
                    out.push(LineMatch {
                        n: c.n,
                        delta: r.d - c.d,
                        length: c.length.min(r.length),
                    });
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn pt(x: f64, y: f64, kind: FeatureKind) -> MapPoint {
        MapPoint {
            p: [x, y],
            kind,
            range: x.hypot(y),
            occluded: false,
        }
    }

    #[test]
    fn points_pair_mutual_nearest_of_one_kind() {
        let g = Gates {
            point: 0.3,
            line_offset: 0.3,
            line_overlap: 0.1,
            line_angle: 0.1,
        };
        let refp = [
            pt(2.0, 1.0, FeatureKind::Corner),
            pt(2.1, 1.0, FeatureKind::EndPoint),
            pt(5.0, 0.0, FeatureKind::Corner),
        ];
        // moved by t = (0.2, 0): current features sit 0.2 nearer
        let mut cur = vec![
            pt(1.8, 1.0, FeatureKind::Corner),
            pt(1.9, 1.0, FeatureKind::EndPoint),
            pt(4.8, 0.0, FeatureKind::Corner),
        ];
        cur.push(MapPoint {
            occluded: true,
            ..pt(4.85, 0.0, FeatureKind::Corner)
        });
        let mut a = Associator::default();
        let mut out = Vec::new();
        a.points(&cur, &refp, [0.2, 0.0], &g, &mut out);
        assert_eq!(out.len(), 3, "{out:?}");
        assert!(out
            .iter()
            .all(|m| (m.t[0] - 0.2).abs() < 1e-12 && m.t[1].abs() < 1e-12));
    }

    #[test]
    fn lines_class_by_normal_and_give_offset_change() {
        let alpha = FRAC_PI_2;
        // a wall x = 3 seen from the reference, x = 2.8 now (moved +0.2 in x), heading 0
        let wall = |d: f64| Line {
            a: 0.0,
            d,
            p0: [d, -1.0],
            p1: [d, 2.0],
            length: 3.0,
            on_grid: true,
            ..Line::default()
        };
        let far = Line {
            a: FRAC_PI_2,
            d: 2.0,
            p0: [3.0, 2.0],
            p1: [-1.0, 2.0],
            length: 4.0,
            on_grid: true,
            ..Line::default()
        };
        let (mut r, mut c) = (Vec::new(), Vec::new());
        to_map_lines(&[wall(3.0), far], 0.0, alpha, 0.1, None, &mut r);
        to_map_lines(&[wall(2.8), far], 0.0, alpha, 0.1, None, &mut c);
        assert_eq!((r[0].class, r[1].class), (0, 1));
        let g = Gates {
            point: 0.3,
            line_offset: 0.3,
            line_overlap: 0.1,
            line_angle: 0.1,
        };
        let mut out = Vec::new();
        Associator::default().lines(&c, &r, [0.0, 0.0], &g, &mut out);
        assert_eq!(out.len(), 2);
        assert!((out[0].delta - 0.2).abs() < 1e-12 && out[0].n == [1.0, 0.0]);
        assert!(out[1].delta.abs() < 1e-12);
        // the same wall seen rotated by 90 degrees in the body lands in the same class
        let mut rotd = Vec::new();
        let w = Line {
            a: -FRAC_PI_2,
            d: 3.0,
            p0: [-1.0, -3.0],
            p1: [2.0, -3.0],
            length: 3.0,
            on_grid: true,
            ..Line::default()
        };
        to_map_lines(&[w], FRAC_PI_2, alpha, 0.1, None, &mut rotd);
        assert_eq!(rotd[0].class, 0);
        assert!((rotd[0].d - 3.0).abs() < 1e-9, "{rotd:?}");
    }
}

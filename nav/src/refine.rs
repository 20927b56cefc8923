//! Step 7 refined (beyond the paper): every point of the frame against the reference frame's
//! lines.
//!
//! The feature solution rests on a handful of matches: in a cluttered room a frame may share
//! two lines and a corner with its reference, and one wrong pair moves it by a decimetre. Each
//! point of the scan that lies on one of the reference's lines is a constraint of the same kind
//! as a line match (`n . t = d - n . q`, along that line's normal), so the points of every line
//! both frames see, walls and furniture alike, pin the translation where a few features could
//! not. The heading stays step 4's: only the translation is refined. Starting from the feature
//! solution, each point pairs with the nearest reference line whose extent it falls within,
//! inside a gate that shrinks over the passes; residuals weigh in with a Cauchy kernel so that
//! a moved chair or a wrong pair pulls little. A direction the lines leave unobserved (a
//! corridor's axis) keeps the feature solution.

use crate::association::MapLine;
use crate::odometry::Normal;
use crate::surfaces::Surfaces;

/// How the refinement pairs and weighs, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineParams {
    /// The pairing gate of each pass, widest first.
    pub gates: [f64; 3],
    /// A point pairs with a line when it projects within this beyond the line's ends.
    pub margin: f64,
    /// Scale of the Cauchy weight `1 / (1 + (r / c)^2)` of a residual `r`.
    pub cauchy: f64,
    /// Fewer paired points than this keep the feature solution.
    pub min_points: usize,
    /// As `Weights::degeneracy_ratio`: weaker directions keep the feature solution.
    pub degeneracy_ratio: f64,
}

/// The translation refined from `t0` (the feature solution, map axes) with `points` (this
/// frame's, map orientation, relative to its vehicle) on `lines` (the reference's); the number
/// of points paired in the last pass. `t0` unchanged when too few pair, or when fewer points
/// lie on the lines after the refinement than before it.
pub fn refine(
    points: &[[f64; 2]],
    lines: &[MapLine],
    t0: [f64; 2],
    p: &RefineParams,
) -> ([f64; 2], usize) {
    let mut t = t0;
    let mut paired = 0;
    for gate in p.gates {
        let mut ne = Normal::default();
        let mut n_used = 0;
        for q in points {
            let x = [q[0] + t[0], q[1] + t[1]];
            let Some((l, r)) = nearest_line(lines, x, gate, p.margin) else {
                continue;
            };
            let w = 1.0 / (1.0 + (r / p.cauchy).powi(2));
            ne.add_line(w, l.n, l.d - (l.n[0] * q[0] + l.n[1] * q[1]));
            n_used += 1;
        }
        if n_used < p.min_points {
            return (t0, n_used);
        }
        let (tn, _, _) = ne.solve(t, p.degeneracy_ratio);
        if !tn.iter().all(|v| v.is_finite()) {
            return (t0, 0);
        }
        t = tn;
        paired = n_used;
    }
    // A refinement must explain more of the scan than where it started: one that moved the
    // points onto other lines (a pass whose gate let a neighbouring wall in) is no refinement.
    let last = p.gates[p.gates.len() - 1];
    if support(points, lines, t, last, p.margin) < support(points, lines, t0, last, p.margin) {
        return (t0, 0);
    }
    (t, paired)
}

/// The points that lie on some line within `gate` at translation `t`.
fn support(points: &[[f64; 2]], lines: &[MapLine], t: [f64; 2], gate: f64, margin: f64) -> usize {
    points
        .iter()
        .filter(|q| nearest_line(lines, [q[0] + t[0], q[1] + t[1]], gate, margin).is_some())
        .count()
}

/// The line `x` lies nearest to within `gate`, `x` projecting within `margin` of its extent;
/// with the signed residual.
fn nearest_line(lines: &[MapLine], x: [f64; 2], gate: f64, margin: f64) -> Option<(&MapLine, f64)> {
    let mut best: Option<(&MapLine, f64)> = None;
    for l in lines {
        let r = l.n[0] * x[0] + l.n[1] * x[1] - l.d;
        if r.abs() >= gate || best.is_some_and(|(_, b)| b.abs() <= r.abs()) {
            continue;
        }
        let s = -l.n[1] * x[0] + l.n[0] * x[1];
        if s >= l.s0 - margin && s <= l.s1 + margin {
            best = Some((l, r));
        }
    }
    best
}

/// How the surface refinement pairs and weighs, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceParams {
    /// The pairing gates, widest first; each runs up to `iterations` solves.
    pub gates: [f64; 4],
    pub iterations: usize,
    /// Scale of the Cauchy weight `1 / (1 + (r / c)^2)` of a residual `r`.
    pub cauchy: f64,
    /// Fewer paired points than this keep the starting translation.
    pub min_points: usize,
    /// As `Weights::degeneracy_ratio`: weaker directions keep the starting translation.
    pub degeneracy_ratio: f64,
    /// A point pairs only with a reference point whose surface faces within this of its own
    /// (cosine of the angle between the normals).
    pub min_normal_cos: f64,
    /// The refined translation is kept only when this share of the frame's points more lie on
    /// the reference's surfaces (within the last gate) than at the start.
    pub min_gain: f64,
}

/// The translation refined from `t0` with `points` (this frame's, map orientation, relative to
/// its vehicle) against the surfaces of the reference's scan: each point against the surface
/// through its nearest reference point, as `refine` does against the reference's lines but with
/// every surface the reference saw, straight or not (a chair, a shelf, a desk's edge). The
/// number of points paired in the last pass; `t0` when too few pair or when the refinement does
/// not put `min_gain` of the points more on the surfaces than the start.
pub fn refine_on_surfaces(
    points: &Surfaces,
    surfaces: &Surfaces,
    t0: [f64; 2],
    p: &SurfaceParams,
) -> ([f64; 2], usize) {
    let mut t = t0;
    let mut paired = 0;
    for gate in p.gates {
        for _ in 0..p.iterations {
            let mut ne = Normal::default();
            let mut n_used = 0;
            for (q, nq) in points.iter() {
                let x = [q[0] + t[0], q[1] + t[1]];
                let Some((_, s, n)) = surfaces.nearest(x, gate) else {
                    continue;
                };
                // A point the reference did not see (behind a door jamb it now sees past)
                // lies nearest the occluding edge, whose surface faces another way.
                if (n[0] * nq[0] + n[1] * nq[1]).abs() < p.min_normal_cos {
                    continue;
                }
                let r = n[0] * (x[0] - s[0]) + n[1] * (x[1] - s[1]);
                let w = 1.0 / (1.0 + (r / p.cauchy).powi(2));
                ne.add_line(w, n, n[0] * (s[0] - q[0]) + n[1] * (s[1] - q[1]));
                n_used += 1;
            }
            if n_used < p.min_points {
                return (t0, n_used);
            }
            let (tn, _, _) = ne.solve(t0, p.degeneracy_ratio);
            if !tn.iter().all(|v| v.is_finite()) {
                return (t0, 0);
            }
            let step = (tn[0] - t[0]).hypot(tn[1] - t[1]);
            t = tn;
            paired = n_used;
            if step < 1e-3 {
                break;
            }
        }
    }
    let last = p.gates[p.gates.len() - 1];
    let on = |t: [f64; 2]| surfaces.count_on(points, 0.0, t, last);
    // A refinement must put clearly more of the scan on the reference's surfaces than its
    // start: in a plain corridor the feature solution is right, and the points would only move
    // it along the axis by their noise.
    let need = p.min_gain * points.len() as f64;
    if (on(t) as f64) < on(t0) as f64 + need.max(1.0) {
        return (t0, 0);
    }
    (t, paired)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall(n: [f64; 2], d: f64, s0: f64, s1: f64) -> MapLine {
        MapLine {
            class: 0,
            n,
            d,
            s0,
            s1,
            length: s1 - s0,
        }
    }

    fn params() -> RefineParams {
        RefineParams {
            gates: [0.2, 0.1, 0.05],
            margin: 0.1,
            cauchy: 0.03,
            min_points: 10,
            degeneracy_ratio: 0.02,
        }
    }

    /// Points along the corner of two walls (x = 3, y = 2) seen from a vehicle displaced by `t`.
    fn corner_points(t: [f64; 2]) -> Vec<[f64; 2]> {
        let mut p: Vec<[f64; 2]> = (0..30)
            .map(|i| [3.0 - t[0], -1.0 + 0.1 * i as f64 - t[1]])
            .collect();
        p.extend((0..30).map(|i| [0.0 + 0.1 * i as f64 - t[0], 2.0 - t[1]]));
        p
    }

    #[test]
    fn points_on_the_reference_lines_pin_the_translation() {
        let lines = [
            wall([1.0, 0.0], 3.0, -1.5, 2.5),
            wall([0.0, 1.0], 2.0, -3.5, 0.5),
        ];
        let truth = [0.2, -0.1];
        // The feature solution is 6 cm off: the points bring it back.
        let (t, paired) = refine(&corner_points(truth), &lines, [0.25, -0.06], &params());
        assert!(
            (t[0] - truth[0]).abs() < 1e-6 && (t[1] - truth[1]).abs() < 1e-6,
            "{t:?}"
        );
        assert_eq!(paired, 60);
    }

    #[test]
    fn an_axis_without_lines_keeps_the_feature_solution() {
        // A corridor: two walls along x only say nothing about x.
        let lines = [
            wall([0.0, 1.0], 1.0, -5.0, 5.0),
            wall([0.0, -1.0], 1.0, -5.0, 5.0),
        ];
        let pts: Vec<[f64; 2]> = (0..40)
            .flat_map(|i| {
                let x = -2.0 + 0.1 * i as f64;
                [[x, 1.05], [x, -0.95]]
            })
            .collect();
        let (t, _) = refine(&pts, &lines, [0.3, -0.02], &params());
        assert!((t[0] - 0.3).abs() < 1e-9, "along the axis: {t:?}");
        assert!((t[1] + 0.05).abs() < 1e-6, "across it: {t:?}");
    }

    #[test]
    fn too_few_points_change_nothing() {
        let lines = [wall([1.0, 0.0], 3.0, -1.5, 2.5)];
        let pts = [[2.9, 0.0], [2.9, 0.1]];
        assert_eq!(
            refine(&pts, &lines, [0.05, 0.0], &params()),
            ([0.05, 0.0], 2)
        );
    }

    fn surface_params() -> SurfaceParams {
        SurfaceParams {
            gates: [0.3, 0.16, 0.085, 0.045],
            iterations: 3,
            cauchy: 0.03,
            min_points: 20,
            degeneracy_ratio: 0.02,
            min_normal_cos: 30f64.to_radians().cos(),
            min_gain: 0.02,
        }
    }

    /// A room's corner with a box before it and a chair-like slant, seen from `pos`.
    fn clutter(pos: [f64; 2]) -> Vec<crate::scan::BeamPoint> {
        use crate::surfaces::tests::along;
        let mut pts = along([3.0, -2.0], [3.0, 2.0], pos, 0.01);
        pts.extend(along([3.0, 2.0], [-1.0, 2.0], pos, 0.01));
        pts.extend(along([1.5, -1.0], [2.0, -0.6], pos, 0.01));
        pts.extend(along([1.0, 0.5], [1.0, 1.0], pos, 0.01));
        pts
    }

    fn surfaces_of(pts: &[crate::scan::BeamPoint], spacing: f64) -> Surfaces {
        let mut s = Surfaces::default();
        let fit = crate::surfaces::FitParams {
            radius: 0.25,
            straightness: 0.2,
            spacing,
        };
        s.build_fitted(pts, 0.0, &fit);
        s
    }

    #[test]
    fn the_surfaces_pin_a_translation_the_features_missed() {
        let reference = surfaces_of(&clutter([0.0, 0.0]), 0.05);
        let truth = [0.12, -0.07];
        let now = surfaces_of(&clutter(truth), 0.0);
        // The feature solution 7 cm off, as one wrong pair leaves it.
        let t0 = [0.05, -0.05];
        let (t, paired) = refine_on_surfaces(&now, &reference, t0, &surface_params());
        assert!(paired > 100, "{paired} points paired");
        let err = (t[0] - truth[0]).hypot(t[1] - truth[1]);
        assert!(err < 0.01, "refined {t:?} against {truth:?}");
    }

    #[test]
    fn a_corridor_axis_keeps_the_start() {
        use crate::surfaces::tests::along;
        let corridor = |pos| {
            let mut p = along([-3.0, 1.0], [3.0, 1.0], pos, 0.01);
            p.extend(along([3.0, -1.0], [-3.0, -1.0], pos, 0.01));
            p
        };
        let reference = surfaces_of(&corridor([0.0, 0.0]), 0.05);
        let now = surfaces_of(&corridor([0.3, 0.04]), 0.0);
        let (t, _) = refine_on_surfaces(&now, &reference, [0.25, 0.0], &surface_params());
        // The truth is 0.3 along it: the walls say nothing there, the start stays.
        assert!((t[0] - 0.25).abs() < 1e-3, "along: {}", t[0]);
        assert!((t[1] - 0.04).abs() < 0.01, "across: {}", t[1]);
    }
}

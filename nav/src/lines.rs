//! Step 3 (docs/METHOD.md section 5): orthogonal least-squares lines in Hesse form
//! `x cos(a) + y sin(a) = d`, `d >= 0` (fitted in `line_fit`, re-exported here as the step's
//! output); segment end points as point features; corners at the
//! intersection of adjacent segments meeting near a multiple of alpha; occlusion flags on end
//! points whose neighbour across a range jump is nearer (a shadow edge moves with the viewer).

pub use crate::line_fit::{fit_line, Line};
use crate::modop::paper_mod;
use crate::scan::BeamPoint;
use crate::segmentation::{is_jump, SegParams, MAX_INDEX_GAP};
use std::f64::consts::PI;

/// What kind of point feature: association only pairs like with like.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FeatureKind {
    Corner,
    EndPoint,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointFeature {
    pub p: [f64; 2],
    pub kind: FeatureKind,
    /// Distance from the scanner, metres (weights fall with it).
    pub range: f64,
    /// Not a reliable physical edge (shadow of a nearer object, scan border, dropped beams,
    /// grazing incidence, a line off the grid): association skips it.
    pub occluded: bool,
    /// Index of the line it ends (the first of the two for a corner).
    pub line: usize,
}

/// Feature extraction thresholds in radians and metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureParams {
    pub alpha: f64,
    /// Adjacent segments turning within this of a multiple of alpha meet at a corner.
    pub corner_tol: f64,
    /// The intersection must lie this close to both end points.
    pub corner_max_gap: f64,
    /// End points on lines seen at less than this incidence (sine) are flagged.
    pub min_incidence_sin: f64,
}

impl FeatureParams {
    pub fn from_config(c: &crate::config::Config) -> Self {
        FeatureParams {
            alpha: c.alpha(),
            corner_tol: c.corner_angle_tol_deg.to_radians(),
            corner_max_gap: c.corner_max_gap_m,
            min_incidence_sin: c.feature_min_incidence_deg.to_radians().sin(),
        }
    }
}

/// Intersection of two lines in Hesse form, None when nearly parallel.
pub fn intersect(l: &Line, m: &Line) -> Option<[f64; 2]> {
    let (s1, c1) = l.a.sin_cos();
    let (s2, c2) = m.a.sin_cos();
    let det = c1 * s2 - s1 * c2;
    if det.abs() < 1e-6 {
        return None;
    }
    Some([(l.d * s2 - m.d * s1) / det, (c1 * m.d - c2 * l.d) / det])
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Whether the end of a segment at point `i` is no reliable physical edge, looking at its
/// neighbour `j` (`None` = the scan's border). Only a range jump to a farther background is
/// one: a nearer neighbour casts the shadow that ends this segment, dropped beams leave the
/// neighbour unknown, and an end inside a continuous surface (no jump, no corner) is where the
/// split happened to cut a curve or a shallow bend, which moves with the viewpoint.
fn occluded_edge(pts: &[BeamPoint], i: usize, j: Option<usize>, sp: &SegParams) -> bool {
    let Some(j) = j else { return true };
    let (a, b) = (&pts[i], &pts[j]);
    if a.index.abs_diff(b.index) > MAX_INDEX_GAP {
        return true;
    }
    !is_jump(a, b, sp) || b.range < a.range
}

/// Step 3's point features: corners where adjacent segments of one cluster meet near a
/// multiple of alpha, and the remaining segment end points with their occlusion flags.
pub fn extract_features(
    pts: &[BeamPoint],
    lines: &[Line],
    sp: &SegParams,
    fp: &FeatureParams,
    out: &mut Vec<PointFeature>,
) {
    out.clear();
    let (alpha, corner_tol, corner_max_gap) = (fp.alpha, fp.corner_tol, fp.corner_max_gap);
    // Seen at grazing incidence an end point's place along the beam is ill-defined, and a
    // wall fading out of range breaks into pieces whose ends are no physical edges.
    let grazing = |l: &Line, p: [f64; 2]| l.d < fp.min_incidence_sin * p[0].hypot(p[1]);
    let mut start_used = false; // the current line's start end already went into a corner
    for (k, l) in lines.iter().enumerate() {
        if !start_used {
            let prev = l.start.checked_sub(1);
            out.push(end_point(
                l.p0,
                k,
                grazing(l, l.p0) || occluded_edge(pts, l.start, prev, sp),
            ));
        }
        start_used = false;
        let corner = lines.get(k + 1).and_then(|m| {
            if m.cluster != l.cluster || m.start > l.end {
                return None;
            }
            let turn = paper_mod(l.direction() - m.direction(), PI);
            if turn.abs() < corner_tol || paper_mod(turn, alpha).abs() > corner_tol {
                return None;
            }
            intersect(l, m)
                .filter(|&x| dist(x, l.p1) < corner_max_gap && dist(x, m.p0) < corner_max_gap)
        });
        match corner {
            Some(x) => {
                out.push(PointFeature {
                    p: x,
                    kind: FeatureKind::Corner,
                    range: x[0].hypot(x[1]),
                    occluded: false,
                    line: k,
                });
                start_used = true;
            }
            None => {
                let next = (l.end < pts.len()).then_some(l.end);
                out.push(end_point(
                    l.p1,
                    k,
                    grazing(l, l.p1) || occluded_edge(pts, l.end - 1, next, sp),
                ));
            }
        }
    }
}

fn end_point(p: [f64; 2], line: usize, occluded: bool) -> PointFeature {
    PointFeature {
        p,
        kind: FeatureKind::EndPoint,
        range: p[0].hypot(p[1]),
        occluded,
        line,
    }
}

/// After heading tracking: point features off the alpha grid are dropped from association.
/// A round pillar splits into two facets whose "corner" and ends float in front of it and move
/// with the viewpoint; a slanted screen is clutter in a world of grid walls. A corner needs
/// both of its lines on the grid, an end point its own.
pub fn flag_off_grid_features(lines: &[Line], feats: &mut [PointFeature]) {
    let on = |k: usize| lines.get(k).is_some_and(|l| l.grid_inlier);
    for f in feats.iter_mut() {
        let grid = match f.kind {
            FeatureKind::Corner => on(f.line) && on(f.line + 1),
            FeatureKind::EndPoint => on(f.line),
        };
        if !grid {
            f.occluded = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn intersection() {
        let l = Line {
            a: 0.0,
            d: 2.0,
            ..Line::default()
        };
        let m = Line {
            a: FRAC_PI_2,
            d: 3.0,
            ..Line::default()
        };
        let x = intersect(&l, &m).expect("not parallel");
        assert!((x[0] - 2.0).abs() < 1e-12 && (x[1] - 3.0).abs() < 1e-12);
        assert!(intersect(
            &l,
            &Line {
                a: PI,
                d: 1.0,
                ..Line::default()
            }
        )
        .is_none());
    }
}

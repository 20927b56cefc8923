//! Step 3 (DESIGN.md section 5): orthogonal least-squares lines in Hesse form
//! `x cos(a) + y sin(a) = d`, `d >= 0`; segment end points as point features; corners at the
//! intersection of adjacent segments meeting near a multiple of alpha; occlusion flags on end
//! points whose neighbour across a range jump is nearer (a shadow edge moves with the viewer).

use crate::modop::paper_mod;
use crate::scan::BeamPoint;
use crate::segmentation::{is_jump, SegParams, MAX_INDEX_GAP};
use std::f64::consts::{FRAC_PI_2, PI};

/// A fitted segment, in the frame of its points.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Line {
    /// Normal angle, radians, (-pi, pi].
    pub a: f64,
    /// Distance of the line from the origin, metres, >= 0.
    pub d: f64,
    /// First and last point projected onto the line (scan order).
    pub p0: [f64; 2],
    pub p1: [f64; 2],
    pub length: f64,
    /// Root-mean-square orthogonal residual, metres.
    pub rms: f64,
    /// Largest orthogonal residual, metres.
    pub max_dev: f64,
    /// Range of the points in the scan's point buffer: `start..end`.
    pub start: usize,
    pub end: usize,
    /// Cluster (run between range jumps) the segment belongs to.
    pub cluster: usize,
    /// Set by heading tracking: the line lies on the alpha grid (not an outlier wall), within
    /// the outlier gate or its own direction noise, whichever is wider.
    pub on_grid: bool,
    /// Set by heading tracking: within the outlier gate itself.
    pub grid_inlier: bool,
}

impl Line {
    /// Direction angle of the line (normal minus 90 degrees), radians.
    pub fn direction(&self) -> f64 {
        self.a - FRAC_PI_2
    }
}

/// Orthogonal least squares: the normal is the covariance's minor axis.
pub fn fit_line(pts: &[BeamPoint], start: usize, end: usize, cluster: usize) -> Line {
    let seg = &pts[start..end];
    let n = seg.len().max(1) as f64;
    let (mut cx, mut cy) = (0.0, 0.0);
    for q in seg {
        cx += q.p[0];
        cy += q.p[1];
    }
    cx /= n;
    cy /= n;
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for q in seg {
        let (dx, dy) = (q.p[0] - cx, q.p[1] - cy);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    // Major axis angle; the normal is perpendicular to it.
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let mut a = theta + FRAC_PI_2;
    let mut d = cx * a.cos() + cy * a.sin();
    if d < 0.0 {
        a += PI;
        d = -d;
    }
    let a = paper_mod(a, 2.0 * PI);
    let (s, c) = a.sin_cos();
    let (mut ss, mut max_dev) = (0.0, 0.0f64);
    for q in seg {
        let e = q.p[0] * c + q.p[1] * s - d;
        ss += e * e;
        max_dev = max_dev.max(e.abs());
    }
    let project = |p: [f64; 2]| {
        let e = p[0] * c + p[1] * s - d;
        [p[0] - e * c, p[1] - e * s]
    };
    let p0 = project(seg.first().map_or([cx, cy], |q| q.p));
    let p1 = project(seg.last().map_or([cx, cy], |q| q.p));
    Line {
        a,
        d,
        p0,
        p1,
        length: (p1[0] - p0[0]).hypot(p1[1] - p0[1]),
        rms: (ss / n).sqrt(),
        max_dev,
        start,
        end,
        cluster,
        on_grid: false,
        grid_inlier: false,
    }
}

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

    fn pts(xy: &[[f64; 2]]) -> Vec<BeamPoint> {
        xy.iter()
            .enumerate()
            .map(|(i, &p)| BeamPoint {
                p,
                range: p[0].hypot(p[1]),
                index: i,
            })
            .collect()
    }

    #[test]
    fn hesse_form_of_known_lines() {
        // y = 2 for x in 0..3: normal +y, d = 2
        let p: Vec<[f64; 2]> = (0..30).map(|i| [i as f64 * 0.1, 2.0]).collect();
        let l = fit_line(&pts(&p), 0, 30, 0);
        assert!(
            (l.a - FRAC_PI_2).abs() < 1e-9 && (l.d - 2.0).abs() < 1e-9,
            "{l:?}"
        );
        assert!((l.length - 2.9).abs() < 1e-9);
        // x = -1.5: normal -x (d >= 0), a = pi
        let p: Vec<[f64; 2]> = (0..30).map(|i| [-1.5, i as f64 * 0.1 - 1.0]).collect();
        let l = fit_line(&pts(&p), 0, 30, 0);
        assert!(
            (l.a.abs() - PI).abs() < 1e-9 && (l.d - 1.5).abs() < 1e-9,
            "{l:?}"
        );
        // slanted line through (1, 1) at 45 degrees outward
        let p: Vec<[f64; 2]> = (0..30)
            .map(|i| [1.0 + i as f64 * 0.05, 1.0 - i as f64 * 0.05])
            .collect();
        let l = fit_line(&pts(&p), 0, 30, 0);
        assert!(
            (l.a - PI / 4.0).abs() < 1e-9 && (l.d - 2f64.sqrt()).abs() < 1e-9,
            "{l:?}"
        );
        assert!(l.rms < 1e-12);
    }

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

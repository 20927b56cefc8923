//! The orthogonal least-squares line in Hesse form `x cos(a) + y sin(a) = d`, `d >= 0`: the
//! primitive that segmentation (step 2) fits while it splits and merges, and that line
//! features (step 3) and heading (step 4) read.

use crate::modop::paper_mod;
use crate::scan::BeamPoint;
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
}

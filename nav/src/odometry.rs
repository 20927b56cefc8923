//! Step 7 (docs/METHOD.md section 5): position tracking by weighted least squares.
//!
//! Unknown: the displacement `t` of the vehicle from the reference frame, in map axes. A point
//! pair says `t = q - p` (two rows), a line pair `n . t = delta` (one row along its normal).
//! With axis normals this is the paper's equation (7), one weighted average per axis.
//! The 2x2 normal equations are solved by hand; a direction with too little information (a
//! corridor seen by its two side walls says nothing about its length) keeps the prediction.

use crate::association::{LineMatch, PointMatch};
use crate::config::{Config, TranslationMode};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    pub mode: TranslationMode,
    pub point: f64,
    pub point_range: f64,
    pub line_per_m: f64,
    pub degeneracy_ratio: f64,
}

impl Weights {
    pub fn from_config(c: &Config) -> Self {
        Weights {
            mode: c.translation_mode,
            point: c.point_weight,
            point_range: c.point_weight_range_m,
            line_per_m: c.line_weight_per_m,
            degeneracy_ratio: c.degeneracy_ratio,
        }
    }

    /// Point weight: range noise and angular spacing both grow with range.
    pub fn of_point(&self, range: f64) -> f64 {
        let q = range / self.point_range;
        self.point / (1.0 + q * q)
    }

    /// Line weight: a longer line averages more points.
    pub fn of_line(&self, length: f64) -> f64 {
        self.line_per_m * length
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Solution {
    /// Displacement from the reference, map axes.
    pub t: [f64; 2],
    /// Number of directions the matches observed (0, 1 or 2); the rest follows `t_pred`.
    pub observed: usize,
    /// With one direction observed, that direction (unit, map axes).
    pub axis: [f64; 2],
    pub points_used: usize,
    pub lines_used: usize,
}

/// Accumulated normal equations `A t = b` (A symmetric).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Normal {
    a: [f64; 3], // a00, a01, a11
    b: [f64; 2],
}

impl Normal {
    fn add_point(&mut self, w: f64, t: [f64; 2]) {
        self.a[0] += w;
        self.a[2] += w;
        self.b[0] += w * t[0];
        self.b[1] += w * t[1];
    }
    pub(crate) fn add_line(&mut self, w: f64, n: [f64; 2], delta: f64) {
        self.a[0] += w * n[0] * n[0];
        self.a[1] += w * n[0] * n[1];
        self.a[2] += w * n[1] * n[1];
        self.b[0] += w * delta * n[0];
        self.b[1] += w * delta * n[1];
    }

    /// Solve, holding `t_pred` along directions whose information is below `ratio` of the
    /// strongest; the solution, how many directions were observed and, with one, which.
    /// Eigen-decomposition of the 2x2 by hand.
    pub(crate) fn solve(&self, t_pred: [f64; 2], ratio: f64) -> ([f64; 2], usize, [f64; 2]) {
        let [a00, a01, a11] = self.a;
        let tr = a00 + a11;
        if tr <= 1e-12 {
            return (t_pred, 0, [0.0; 2]);
        }
        let disc = (0.25 * (a00 - a11) * (a00 - a11) + a01 * a01).sqrt();
        let (l1, l2) = (0.5 * tr + disc, 0.5 * tr - disc);
        if l2 > ratio * l1 {
            let det = a00 * a11 - a01 * a01;
            let t = [
                (a11 * self.b[0] - a01 * self.b[1]) / det,
                (a00 * self.b[1] - a01 * self.b[0]) / det,
            ];
            return (t, 2, [0.0; 2]);
        }
        // Strong eigenvector e1 of A for l1: solve only along it, t = t_pred + s e1.
        let e1 = if a01.abs() > 1e-12 {
            let v = [l1 - a11, a01];
            let n = v[0].hypot(v[1]);
            [v[0] / n, v[1] / n]
        } else if a00 >= a11 {
            [1.0, 0.0]
        } else {
            [0.0, 1.0]
        };
        let at = [
            a00 * t_pred[0] + a01 * t_pred[1],
            a01 * t_pred[0] + a11 * t_pred[1],
        ];
        let s = (e1[0] * (self.b[0] - at[0]) + e1[1] * (self.b[1] - at[1])) / l1;
        ([t_pred[0] + s * e1[0], t_pred[1] + s * e1[1]], 1, e1)
    }
}

/// Weighted least squares of the displacement over all matches the mode admits, then twice more
/// without matches whose residual exceeds a gate shrinking to `outlier` metres (a moved object,
/// a wrong pair). A pass that would keep nothing keeps the previous solution.
pub fn solve(
    points: &[PointMatch],
    lines: &[LineMatch],
    w: &Weights,
    t_pred: [f64; 2],
    outlier: f64,
) -> Solution {
    let use_points = w.mode != TranslationMode::Lines;
    let use_lines = w.mode != TranslationMode::Points;
    let mut t = t_pred;
    let mut sol = Solution {
        t,
        ..Solution::default()
    };
    for gate in [f64::INFINITY, 2.0 * outlier, outlier] {
        let mut ne = Normal::default();
        let (mut np, mut nl) = (0, 0);
        let keep = |r: f64| r < gate;
        if use_points {
            for m in points {
                if keep((m.t[0] - t[0]).hypot(m.t[1] - t[1])) {
                    ne.add_point(w.of_point(m.range), m.t);
                    np += 1;
                }
            }
        }
        if use_lines {
            for m in lines {
                if keep((m.n[0] * t[0] + m.n[1] * t[1] - m.delta).abs()) {
                    ne.add_line(w.of_line(m.length), m.n, m.delta);
                    nl += 1;
                }
            }
        }
        if np + nl == 0 && gate.is_finite() {
            break;
        }
        let (tn, observed, axis) = ne.solve(t_pred, w.degeneracy_ratio);
        t = tn;
        sol = Solution {
            t,
            observed,
            axis,
            points_used: np,
            lines_used: nl,
        };
    }
    sol
}

#[cfg(test)]
mod tests {
    use super::*;

    fn weights(mode: TranslationMode) -> Weights {
        let mut w = Weights::from_config(&Config::default());
        w.mode = mode;
        w
    }

    #[test]
    fn axis_lines_are_one_average_per_axis() {
        let lines = [
            LineMatch {
                n: [1.0, 0.0],
                delta: 0.10,
                length: 1.0,
            },
            LineMatch {
                n: [1.0, 0.0],
                delta: 0.13,
                length: 2.0,
            },
            LineMatch {
                n: [0.0, 1.0],
                delta: -0.05,
                length: 3.0,
            },
        ];
        let s = solve(
            &[],
            &lines,
            &weights(TranslationMode::Lines),
            [0.0, 0.0],
            0.2,
        );
        assert!(
            (s.t[0] - 0.12).abs() < 1e-12 && (s.t[1] + 0.05).abs() < 1e-12,
            "{s:?}"
        );
        assert_eq!(s.observed, 2);
    }

    #[test]
    fn corridor_holds_the_prediction_along_its_axis() {
        let lines = [
            LineMatch {
                n: [0.0, 1.0],
                delta: 0.02,
                length: 5.0,
            },
            LineMatch {
                n: [0.0, 1.0],
                delta: 0.02,
                length: 5.0,
            },
        ];
        let s = solve(
            &[],
            &lines,
            &weights(TranslationMode::Both),
            [0.3, 0.0],
            0.2,
        );
        assert_eq!(s.observed, 1);
        assert!(
            (s.t[0] - 0.3).abs() < 1e-12 && (s.t[1] - 0.02).abs() < 1e-12,
            "{s:?}"
        );
        let s = solve(&[], &[], &weights(TranslationMode::Both), [0.3, -0.1], 0.2);
        assert_eq!((s.observed, s.t), (0, [0.3, -0.1]));
    }

    #[test]
    fn modes_select_matches_and_outliers_drop() {
        let pts = [
            PointMatch {
                t: [0.1, 0.2],
                range: 2.0,
            },
            PointMatch {
                t: [0.1, 0.2],
                range: 4.0,
            },
            PointMatch {
                t: [0.1, 0.2],
                range: 3.0,
            },
            PointMatch {
                t: [0.6, 0.2],
                range: 1.0,
            }, // a moved object
        ];
        let lines = [LineMatch {
            n: [1.0, 0.0],
            delta: 0.5,
            length: 1.0,
        }];
        let s = solve(
            &pts,
            &lines,
            &weights(TranslationMode::Points),
            [0.0, 0.0],
            0.15,
        );
        assert!(
            (s.t[0] - 0.1).abs() < 1e-9 && (s.t[1] - 0.2).abs() < 1e-9,
            "{s:?}"
        );
        assert_eq!((s.points_used, s.lines_used), (3, 0));
        let s = solve(
            &pts,
            &lines,
            &weights(TranslationMode::Lines),
            [0.0, 0.0],
            0.15,
        );
        assert_eq!(s.observed, 1);
        assert!((s.t[0] - 0.5).abs() < 1e-9 && s.t[1].abs() < 1e-12, "{s:?}");
    }
}

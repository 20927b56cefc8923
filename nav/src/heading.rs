//! Step 4 (docs/METHOD.md section 5): rotation tracking on the alpha grid.
//!
//! Every wall's direction is a multiple of alpha in the map. A line seen at body direction `b`
//! from a vehicle at heading `psi` lies at map direction `psi + b`, so its residual
//! `r = (psi_prev + b) % alpha` (the paper's operator, equation 2) is minus the rotation since
//! the last frame. A length-weighted consensus of residuals gives `dpsi = -consensus`.
//!
//! Aliasing: the residual only knows the rotation modulo alpha. A true rotation below alpha/2
//! between frames is tracked; above alpha/2 the estimate is off by exactly alpha (a 50 degree
//! turn with alpha = 90 reads as -40). The optional gyro prediction moves that limit from the
//! rotation itself to the prediction's error.
//!
//! Votes: the paper weights lines by length (`HeadingWeight::Length`); the default here is
//! the inverse variance of each line's direction (`Information`, points times length squared),
//! which halved the heading error on synthetic scans at the UTM-30LX's 30 mm range noise.
//!
//! Without a gyro (beyond the paper, docs/METHOD_NOTES.md): the rotation prediction is the turn
//! read from this frame's and the previous frame's lines (`turn`; where those are unsure, from
//! aligning both frames' points, `point_turn`), and the grid is chosen by an
//! error belief carried from frame to frame in which each line is a wall or clutter (`belief`),
//! instead of by each frame's strongest consensus.

mod belief;
mod gate;
mod point_turn;
mod turn;

pub use belief::{shape_sigma, Belief, BeliefParams, Evidence};
pub use point_turn::PointTurn;
pub use turn::{Turn, TurnParams, TurnTracker};

use crate::config::HeadingWeight;
use crate::lines::Line;
use crate::modop::paper_mod;

/// `(psi + b) % alpha`: how far the line's map direction is off the grid.
pub fn heading_residual(psi: f64, b: f64, alpha: f64) -> f64 {
    paper_mod(psi + b, alpha)
}

/// Result of one frame of heading tracking.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeadingUpdate {
    /// Heading in the map frame, (-pi, pi].
    pub psi: f64,
    /// Change since the previous frame (prediction included).
    pub dpsi: f64,
    /// Lines that voted and agreed with the consensus.
    pub lines_used: usize,
    /// False when the heading coasted on the prediction (no usable line).
    pub ok: bool,
}

#[derive(Debug, Clone)]
pub struct HeadingTracker {
    alpha: f64,
    outlier: f64,
    min_line: f64,
    weighting: HeadingWeight,
    psi: f64,
    initialized: bool,
    /// (residual, weight) of this frame's voting lines; kept to avoid allocating per frame.
    votes: Vec<(f64, f64)>,
    /// The votes within the gate around the prediction.
    gated: Vec<(f64, f64)>,
    /// The error belief carried between frames without a gyro (`update_with_belief`).
    belief: Belief,
    evidence: Vec<Evidence>,
    /// The voting lines' fit rms, for the scan's noise (`belief::scan_noise`).
    rms: Vec<f64>,
}

/// `HeadingWeight::Fit`: a fit's rms below this is taken as this (a scanner's range noise is
/// never zero; a line of few points can fit better than its points are), metres.
pub const FIT_NOISE_FLOOR_M: f64 = 0.01;

/// The consensus of the lines near the gyro prediction is taken when its support is at least
/// this share of the strongest consensus overall.
pub const GATED_MIN_SHARE: f64 = 0.25;

impl HeadingTracker {
    /// `alpha`, `outlier` in radians; lines shorter than `min_line` metres do not vote.
    pub fn new(alpha: f64, outlier: f64, min_line: f64) -> Self {
        Self::with_weighting(alpha, outlier, min_line, HeadingWeight::Length)
    }

    /// As `new`, with the given vote weighting.
    pub fn with_weighting(
        alpha: f64,
        outlier: f64,
        min_line: f64,
        weighting: HeadingWeight,
    ) -> Self {
        HeadingTracker {
            weighting,
            alpha,
            outlier,
            min_line,
            psi: 0.0,
            initialized: false,
            votes: Vec::with_capacity(64),
            gated: Vec::with_capacity(64),
            belief: Belief::uniform(alpha),
            evidence: Vec::with_capacity(64),
            rms: Vec::with_capacity(64),
        }
    }

    /// A line's vote. `Length` is the paper's; `Information` is the inverse variance of the
    /// fitted direction, n * L^2 / (12 sigma^2) up to the constant: a long wall of many points
    /// is far more certain than its length alone says (halves the heading error at 30 mm noise).
    fn weight(&self, l: &Line) -> f64 {
        match self.weighting {
            HeadingWeight::Length => l.length,
            HeadingWeight::Information => (l.end - l.start) as f64 * l.length * l.length,
            HeadingWeight::Fit => {
                let sigma = l.rms.max(FIT_NOISE_FLOOR_M);
                (l.end - l.start) as f64 * l.length * l.length / (sigma * sigma)
            }
        }
    }

    /// Change how lines vote from the next frame on.
    pub fn set_weighting(&mut self, weighting: HeadingWeight) {
        self.weighting = weighting;
    }

    /// Turn the heading by `d` radians, the belief with it: a correction from outside step 4
    /// (`localizer/keyframe_turn.rs`) that the next frame predicts from.
    pub fn turn_by(&mut self, d: f64) {
        self.psi = crate::modop::wrap_pi(self.psi + d);
    }

    /// How well the heading is known after the last frame, radians: the error belief's
    /// spread (`update_with_belief`; meaningless after the other updates).
    pub fn belief_sigma(&self) -> f64 {
        self.belief.spread()
    }

    pub fn psi(&self) -> f64 {
        self.psi
    }

    /// Whether a first frame with lines has fixed the map frame.
    pub fn initialized(&self) -> bool {
        self.initialized
    }

    /// One frame. `prediction` is the rotation expected since the last frame (gyro), 0 without.
    /// Sets `on_grid` on every line within the outlier gate of the consensus.
    /// The first frame with lines defines the map frame: `psi_0 = -consensus` of the residuals
    /// at psi = 0, so the wall direction nearest the initial heading becomes map x.
    pub fn update(&mut self, lines: &mut [Line], prediction: f64) -> HeadingUpdate {
        self.update_within(lines, prediction, f64::INFINITY)
    }

    /// Each long enough line votes with its residual to the grid at the predicted heading.
    fn collect_votes(&mut self, lines: &[Line], pred: f64) {
        self.votes.clear();
        for l in lines.iter().filter(|l| l.length >= self.min_line) {
            self.votes.push((
                heading_residual(pred, l.direction(), self.alpha),
                self.weight(l),
            ));
        }
    }

    /// No consensus: no line is on the grid, the heading coasts on the prediction.
    fn coast(&mut self, lines: &mut [Line], pred: f64, prev: f64) -> HeadingUpdate {
        for l in lines.iter_mut() {
            l.on_grid = false;
            l.grid_inlier = false;
        }
        if self.initialized {
            self.psi = pred;
        }
        HeadingUpdate {
            psi: self.psi,
            dpsi: self.psi - prev,
            lines_used: 0,
            ok: false,
        }
    }

    /// A short line's direction is noisy: it is on the grid when within the outlier gate or
    /// within three of its own direction sigmas (a 0.4 m pillar face at 30 mm noise is
    /// +-3 degrees), so short grid walls still count for association.
    /// Point features keep the strict gate (`grid_inlier`): a noisy short line's ends and
    /// corners are the noisiest features there are.
    fn mark_grid(&self, lines: &mut [Line]) {
        for l in lines.iter_mut() {
            let r = heading_residual(self.psi, l.direction(), self.alpha).abs();
            l.grid_inlier = r < self.outlier;
            l.on_grid = r < self.outlier.max(3.0 * direction_sigma(l));
        }
    }
}

/// Standard deviation of a fitted line's direction, radians: for n points spread evenly over
/// length L with orthogonal noise sigma (estimated by the fit's rms), sigma * sqrt(12 / n) / L.
pub fn direction_sigma(l: &Line) -> f64 {
    let n = (l.end - l.start).max(2) as f64;
    l.rms * (12.0 / n).sqrt() / l.length.max(1e-3)
}

/// Weighted consensus of residuals on the circle of circumference alpha: the mode with the most
/// supporting weight within `tol`, refined by the weighted mean of its inliers. Returns the
/// consensus and the number of inliers; None without votes.
pub fn consensus(votes: &[(f64, f64)], alpha: f64, tol: f64) -> Option<(f64, usize)> {
    consensus_with_support(votes, alpha, tol).map(|(c, n, _)| (c, n))
}

/// As `consensus`, also returning the supporting weight of the mode.
pub fn consensus_with_support(
    votes: &[(f64, f64)],
    alpha: f64,
    tol: f64,
) -> Option<(f64, usize, f64)> {
    let support = |c: f64| -> f64 {
        votes
            .iter()
            .filter(|(r, _)| paper_mod(r - c, alpha).abs() < tol)
            .map(|(_, w)| w)
            .sum()
    };
    // O(n^2) over a few dozen lines: robust against outlier walls where a plain mean is not.
    let (c, best) =
        votes
            .iter()
            .map(|&(r, _)| (r, support(r)))
            .fold(None, |acc: Option<(f64, f64)>, x| match acc {
                Some(a) if a.1 >= x.1 => Some(a),
                _ => Some(x),
            })?;
    if best <= 0.0 {
        return None;
    }
    let (c, used) = refine(votes, c, alpha, tol);
    Some((c, used, best))
}

/// Weighted mean of the residuals within `tol` of `c`, three times over; returns the refined
/// consensus and its number of inliers.
fn refine(votes: &[(f64, f64)], mut c: f64, alpha: f64, tol: f64) -> (f64, usize) {
    let mut used = 0;
    for _ in 0..3 {
        let (mut sw, mut swr) = (0.0, 0.0);
        used = 0;
        for &(r, w) in votes {
            let e = paper_mod(r - c, alpha);
            if e.abs() < tol {
                sw += w;
                swr += w * e;
                used += 1;
            }
        }
        if sw <= 0.0 {
            break;
        }
        c = paper_mod(c + swr / sw, alpha);
    }
    (c, used)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::modop::wrap_pi;
    use proptest::prelude::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, FRAC_PI_6, PI};

    /// Lines of a grid world seen from heading `psi`: map directions k*alpha, plus one outlier.
    fn lines_at(psi: f64, alpha: f64, outlier: bool) -> Vec<Line> {
        let mut v: Vec<Line> = (0..4)
            .map(|k| {
                let b = k as f64 * alpha - psi + 0.001 * (k as f64 - 1.5);
                Line {
                    a: b + FRAC_PI_2,
                    length: 2.0 + k as f64,
                    ..Line::default()
                }
            })
            .collect();
        if outlier {
            v.push(Line {
                a: 0.5 * alpha - psi + 0.1 + FRAC_PI_2,
                length: 3.0,
                ..Line::default()
            });
        }
        v
    }

    #[test]
    fn first_frame_picks_nearest_wall_direction() {
        let alpha = FRAC_PI_2;
        let mut t = HeadingTracker::new(alpha, 4f64.to_radians(), 0.4);
        // Vehicle 30 degrees from a wall: map x is that wall, psi_0 = 30 degrees.
        let u = t.update(&mut lines_at(FRAC_PI_6, alpha, true), 0.0);
        assert!(u.ok && (u.psi - FRAC_PI_6).abs() < 2e-3, "{u:?}");
        assert_eq!(u.lines_used, 4, "the outlier wall is rejected");
        // 60 degrees: the nearer wall direction is 90 degrees away, psi_0 = -30.
        let mut t = HeadingTracker::new(alpha, 4f64.to_radians(), 0.4);
        let u = t.update(&mut lines_at(FRAC_PI_3, alpha, false), 0.0);
        assert!((u.psi + FRAC_PI_6).abs() < 2e-3, "{u:?}");
    }

    #[test]
    fn coasts_without_lines() {
        let alpha = FRAC_PI_2;
        let mut t = HeadingTracker::new(alpha, 4f64.to_radians(), 0.4);
        t.update(&mut lines_at(0.1, alpha, false), 0.0);
        let u = t.update(&mut [], 0.05);
        assert!(
            !u.ok && (u.psi - 0.15).abs() < 2e-3 && u.lines_used == 0,
            "{u:?}"
        );
    }

    #[test]
    fn gyro_prediction_extends_the_limit() {
        let alpha = FRAC_PI_2;
        let mut t = HeadingTracker::new(alpha, 4f64.to_radians(), 0.4);
        t.update(&mut lines_at(0.0, alpha, false), 0.0);
        // 60 degree turn in one frame: aliases without prediction, tracks with it.
        let turn = 60f64.to_radians();
        let mut plain = t.clone();
        let u = plain.update(&mut lines_at(turn, alpha, false), 0.0);
        assert!((u.psi - (turn - alpha)).abs() < 2e-3, "{u:?}");
        let u = t.update(&mut lines_at(turn, alpha, false), turn + 0.05);
        assert!((u.psi - turn).abs() < 2e-3, "{u:?}");
    }

    proptest! {
        #[test]
        fn tracks_below_half_alpha_aliases_above(alpha_deg in prop_oneof![Just(90.0f64), Just(45.0), Just(30.0)],
                                                 psi0 in -PI..PI, frac in 0.02f64..0.98, sign in prop_oneof![Just(1.0f64), Just(-1.0)]) {
            let alpha = alpha_deg.to_radians();
            let mut t = HeadingTracker::new(alpha, 2f64.to_radians(), 0.4);
            t.update(&mut lines_at(psi0, alpha, false), 0.0);
            let start = t.psi(); // psi0 reduced to the nearest grid direction
            let delta = sign * frac * alpha;
            let u = t.update(&mut lines_at(psi0 + delta, alpha, false), 0.0);
            let got = wrap_pi(u.psi - start);
            let margin = 0.01;
            if frac < 0.5 - margin {
                prop_assert!((got - delta).abs() < 3e-3, "delta {delta} got {got}");
            } else if frac > 0.5 + margin {
                prop_assert!((got - (delta - sign * alpha)).abs() < 3e-3, "delta {delta} got {got}");
            }
        }
    }
}

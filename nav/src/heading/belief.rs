//! The heading's error modulo alpha as a belief carried from frame to frame (beyond the paper;
//! used without a gyro).
//!
//! The paper's consensus takes each frame's strongest mode of residuals as the grid. In a
//! cluttered room a single scan's strongest mode can be a desk set 16 degrees off the walls: a
//! long, straight, dense segment outweighs several short walls. Here each line is evidence of
//! a mixture: with probability `p_wall` a wall, whose residual is the predicted heading's error
//! up to the line's own direction noise (from its fit: rms, points, length) and the walls' own
//! departure from the grid; otherwise clutter, equally likely at any residual. The product over
//! the lines rewards several lines that agree far more than one precise line, however long.
//! The belief of the previous frame, turned with the rotation prediction (the turn read from
//! the scans) and widened by that prediction's uncertainty, is the prior: walls seen a moment
//! ago still count while furniture fills this scan, and a mode far from the prediction wins
//! only on strong evidence.

use super::{heading_residual, HeadingTracker, HeadingUpdate, FIT_NOISE_FLOOR_M};
use crate::lines::Line;
use crate::modop::{paper_mod, wrap_pi};
use std::f64::consts::TAU;

/// Bins per alpha.
const BINS: usize = 180;

/// One line's evidence: its residual to the grid at the predicted heading and its standard
/// deviation, radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evidence {
    pub residual: f64,
    pub sigma: f64,
    /// How many pieces of evidence the line counts as (`evidence_count`).
    pub count: f64,
}

/// The belief over the predicted heading's error, on the circle of circumference alpha.
#[derive(Debug, Clone)]
pub struct Belief {
    alpha: f64,
    /// Log of the (unnormalized) belief per bin; bin k is the error `(k - BINS/2) * alpha / BINS`.
    log_b: Vec<f64>,
    scratch: Vec<f64>,
}

impl Belief {
    /// A belief that knows nothing.
    pub fn uniform(alpha: f64) -> Self {
        Belief {
            alpha,
            log_b: vec![0.0; BINS],
            scratch: vec![0.0; BINS],
        }
    }

    fn width(&self) -> f64 {
        self.alpha / BINS as f64
    }

    fn error_of(&self, k: usize) -> f64 {
        (k as f64 - (BINS / 2) as f64) * self.width()
    }

    /// Forget everything (no prediction worth the name: the first frame, after a gap).
    pub fn reset(&mut self) {
        self.log_b.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Widen by a prediction of standard deviation `sigma` radians (a Gaussian blur on the
    /// circle; at a quarter of alpha or more the belief is as good as uniform).
    pub fn predict(&mut self, sigma: f64) {
        if !(sigma.is_finite() && sigma < 0.25 * self.alpha) {
            self.reset();
            return;
        }
        let h = self.width();
        let reach = ((3.0 * sigma / h).ceil() as usize).min(BINS / 2);
        let kernel: Vec<f64> = (0..=reach)
            .map(|j| (-0.5 * (j as f64 * h / sigma.max(1e-9)).powi(2)).exp())
            .collect();
        let peak = self.log_b.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let b: Vec<f64> = self.log_b.iter().map(|v| (v - peak).exp()).collect();
        for k in 0..BINS {
            let mut s = b[k] * kernel[0];
            for (j, w) in kernel.iter().enumerate().skip(1) {
                s += w * (b[(k + j) % BINS] + b[(k + BINS - j % BINS) % BINS]);
            }
            // A floor keeps every error possible: a prediction is never certain.
            self.scratch[k] = (s + 1e-12).ln();
        }
        std::mem::swap(&mut self.log_b, &mut self.scratch);
    }

    /// Multiply in the lines' evidence; `p_wall` is the prior chance that a line is a wall.
    pub fn update(&mut self, evidence: &[Evidence], p_wall: f64) {
        let clutter = (1.0 - p_wall) / self.alpha;
        for k in 0..BINS {
            let e = self.error_of(k);
            let mut ll = 0.0;
            for ev in evidence {
                let d = paper_mod(e - ev.residual, self.alpha) / ev.sigma;
                let wall = p_wall * (-0.5 * d * d).exp() / (ev.sigma * TAU.sqrt());
                ll += ev.count * ((wall + clutter).ln() - clutter.ln());
            }
            self.log_b[k] += ll;
        }
        let peak = self.log_b.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        self.log_b.iter_mut().for_each(|v| *v -= peak);
    }

    /// The bin of the belief's peak.
    fn peak(&self) -> usize {
        let first_max = |a: (usize, f64), (k, &v): (usize, &f64)| if v > a.1 { (k, v) } else { a };
        self.log_b
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), first_max)
            .0
    }

    /// The most likely error, refined to the belief's mean over the bins around the peak.
    pub fn best(&self) -> f64 {
        let k = self.peak();
        let (mut sw, mut swe) = (0.0, 0.0);
        for j in -4i64..=4 {
            let i = (k as i64 + j).rem_euclid(BINS as i64) as usize;
            let w = self.log_b[i].exp();
            sw += w;
            swe += w * j as f64;
        }
        self.error_of(k) + self.width() * swe / sw
    }

    /// The belief's standard deviation about its peak, radians: over the bins within 5 degrees
    /// of it (another grid's mode farther out is not this one's spread), with a bin's own
    /// width as the floor (a belief held in one bin is known to a bin, no better).
    pub fn spread(&self) -> f64 {
        let k = self.peak();
        let reach = (5f64.to_radians() / self.width()).round() as i64;
        let (mut sw, mut swe, mut swee) = (0.0, 0.0, 0.0);
        for j in -reach..=reach {
            let i = (k as i64 + j).rem_euclid(BINS as i64) as usize;
            let w = self.log_b[i].exp();
            let e = j as f64 * self.width();
            sw += w;
            swe += w * e;
            swee += w * e * e;
        }
        let mean = swe / sw;
        let var = (swee / sw - mean * mean).max(0.0);
        (var + self.width() * self.width() / 12.0).sqrt()
    }

    /// Re-centre after the heading was corrected by `-shift` (the error `shift` becomes 0).
    pub fn shift(&mut self, shift: f64) {
        let s = shift / self.width();
        let (whole, frac) = (s.floor(), s - s.floor());
        for k in 0..BINS {
            let i0 = (k as i64 + whole as i64).rem_euclid(BINS as i64) as usize;
            let i1 = (i0 + 1) % BINS;
            self.scratch[k] = (1.0 - frac) * self.log_b[i0] + frac * self.log_b[i1];
        }
        std::mem::swap(&mut self.log_b, &mut self.scratch);
    }
}

/// How lines weigh in on the belief (`update_with_belief`), radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeliefParams {
    /// Standard deviation of the rotation prediction.
    pub sigma_pred: f64,
    /// How far real walls stray from the grid, added to each line's own direction noise.
    pub grid_sigma: f64,
    /// Prior chance that a line is a wall.
    pub p_wall: f64,
    /// Whether a line's count is divided by its fit's excess over the scan's noise
    /// (`evidence_count`).
    pub count_by_fit: bool,
}

/// How many pieces of wall evidence a line counts as: its length over the shortest voting
/// line's (a long wall is several short ones that agree), and with `noise` (metres) divided by
/// how many times its fit rms exceeds that noise. A straight wall fits to the noise however
/// long it is; a segment that spans a desk and the wall behind it, a bent edge or a shelf fits
/// several times worse, its direction is none of its surfaces', and counted by length alone it
/// outvotes a clean wall. On the development log such segments (rms 0.03 to 0.05 m over 0.6 to
/// 1.5 m, their fitted direction swinging 10 degrees from one scan to the next) carried the
/// heading 10 degrees off for frames at a time.
pub fn evidence_count(l: &Line, min_line: f64, noise: Option<f64>) -> f64 {
    let count = l.length / min_line.max(1e-3);
    match noise {
        Some(noise) => count * noise / l.rms.max(noise),
        None => count,
    }
}

/// The scan's range noise as its lines show it: the median fit rms of its voting lines (into
/// `scratch`), at least `FIT_NOISE_FLOOR_M`. Scanners differ (1 cm for a SICK, 3 cm for a
/// UTM-30LX): in a scan whose lines fit at 3 cm, a line at 3 cm is a straight one. The median,
/// not the straightest line: a short line of few points can fit below the noise by chance.
pub fn scan_noise(lines: &[Line], min_line: f64, scratch: &mut Vec<f64>) -> f64 {
    scratch.clear();
    scratch.extend(lines.iter().filter(|l| l.length >= min_line).map(|l| l.rms));
    if scratch.is_empty() {
        return FIT_NOISE_FLOOR_M;
    }
    let mid = scratch.len() / 2;
    let (_, median, _) = scratch.select_nth_unstable_by(mid, f64::total_cmp);
    median.max(FIT_NOISE_FLOOR_M)
}

/// Standard deviation of a line's direction as evidence of a wall, radians: the scanner's noise
/// averages out over the points (`FIT_NOISE_FLOOR_M`, as `direction_sigma`), but a fit rms
/// beyond it is the segment's own shape (a bent desk edge, a ragged shelf), which does not:
/// it tilts the fit by about twice the rms over the length, however many points there are.
pub fn shape_sigma(l: &Line) -> f64 {
    let n = (l.end - l.start).max(2) as f64;
    let len = l.length.max(1e-3);
    let noise = FIT_NOISE_FLOOR_M * (12.0 / n).sqrt() / len;
    let excess = (l.rms * l.rms - FIT_NOISE_FLOOR_M * FIT_NOISE_FLOOR_M)
        .max(0.0)
        .sqrt();
    noise.hypot(2.0 * excess / len)
}

impl HeadingTracker {
    /// As `update`, the grid chosen by the error belief carried from frame to frame (beyond the
    /// paper; `heading/belief.rs`): the prior is the last frame's belief widened by the
    /// prediction's uncertainty, each line is evidence that is either a wall or clutter. The
    /// correction is the belief's peak, so the prediction and the lines are weighed by their
    /// uncertainties (a Bayes filter on the circle); lines within the outlier gate of it are
    /// the ones used, and a frame with none of them counts as coasting.
    pub fn update_with_belief(
        &mut self,
        lines: &mut [Line],
        prediction: f64,
        p: &BeliefParams,
    ) -> HeadingUpdate {
        let prev = self.psi;
        let pred = if self.initialized {
            self.belief.predict(p.sigma_pred);
            wrap_pi(prev + prediction)
        } else {
            self.belief.reset();
            0.0
        };
        self.evidence.clear();
        self.votes.clear();
        let noise = p
            .count_by_fit
            .then(|| scan_noise(lines, self.min_line, &mut self.rms));
        for l in lines.iter().filter(|l| l.length >= self.min_line) {
            let residual = heading_residual(pred, l.direction(), self.alpha);
            let sigma = shape_sigma(l).hypot(p.grid_sigma);
            let count = evidence_count(l, self.min_line, noise);
            self.evidence.push(Evidence {
                residual,
                sigma,
                count,
            });
            self.votes.push((residual, 1.0 / (sigma * sigma)));
        }
        if self.evidence.is_empty() {
            return self.coast(lines, pred, prev);
        }
        self.belief.update(&self.evidence, p.p_wall);
        let c = self.belief.best();
        let used = self
            .votes
            .iter()
            .filter(|(r, _)| paper_mod(r - c, self.alpha).abs() < self.outlier)
            .count();
        self.belief.shift(c);
        self.accept(lines, pred - c, prev, used, used > 0)
    }

    /// The heading corrected to `psi`: the lines on its grid marked, the update reported.
    pub(super) fn accept(
        &mut self,
        lines: &mut [Line],
        psi: f64,
        prev: f64,
        used: usize,
        ok: bool,
    ) -> HeadingUpdate {
        self.psi = wrap_pi(psi);
        self.initialized = true;
        self.mark_grid(lines);
        HeadingUpdate {
            psi: self.psi,
            dpsi: wrap_pi(self.psi - prev),
            lines_used: used,
            ok,
        }
    }
}

#[cfg(test)]
mod tests;

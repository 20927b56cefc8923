//! Which beams can reach a primitive: beams sorted by plan azimuth, seen from their mean origin.
//!
//! The beams of one scan start within a few centimetres of each other, so a primitive subtends an
//! azimuth interval seen from their mean origin, widened by `asin(spread / distance)` for the
//! origins' spread. Only beams inside it are tested. The filter only has to be conservative: the
//! tests themselves and the order a beam meets its primitives decide every result, so the
//! widening is generous (`PAD_RAD`) and a beam with almost no plan direction meets everything.

use crate::hits::Beam;
use std::f64::consts::PI;

const TWO_PI: f64 = 2.0 * PI;
/// Extra widening of every interval (rad): far beyond the rounding of atan2 and asin.
const PAD_RAD: f64 = 1e-6;
/// A beam whose plan direction is shorter than this is tested against every primitive.
const STEEP_PLAN: f64 = 1e-3;

pub struct Broad {
    pub cx: f64,
    pub cy: f64,
    spread: f64,
    /// Beam indices by increasing azimuth, and their azimuths.
    order: Vec<usize>,
    phi: Vec<f64>,
    steep: Vec<usize>,
}

impl Broad {
    pub fn new(beams: &[Beam]) -> Broad {
        let n = beams.len() as f64;
        let cx = beams.iter().map(|b| b.ox).sum::<f64>() / n;
        let cy = beams.iter().map(|b| b.oy).sum::<f64>() / n;
        // A plain square root, not `hypot`: a rounding either way is far inside the 1e-9.
        let spread = beams
            .iter()
            .map(|b| ((b.ox - cx) * (b.ox - cx) + (b.oy - cy) * (b.oy - cy)).sqrt())
            .fold(0.0, f64::max)
            + 1e-9;
        let mut steep = Vec::new();
        let mut keyed: Vec<(f64, usize)> = Vec::with_capacity(beams.len());
        for (i, b) in beams.iter().enumerate() {
            if b.dx.hypot(b.dy) < STEEP_PLAN {
                steep.push(i);
            } else {
                keyed.push((b.dy.atan2(b.dx), i));
            }
        }
        keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
        Broad {
            cx,
            cy,
            spread,
            order: keyed.iter().map(|k| k.1).collect(),
            phi: keyed.iter().map(|k| k.0).collect(),
            steep,
        }
    }

    /// The widening for a primitive at plan distance `dist`; None: it is too near, all beams.
    pub fn pad(&self, dist: f64) -> Option<f64> {
        if dist.is_finite() && dist > self.spread * 1.001 {
            Some((self.spread / dist).min(1.0).asin() + PAD_RAD)
        } else {
            None
        }
    }

    /// Calls `f` with every beam whose azimuth is in [lo, lo + width] (None: every beam), each
    /// beam once, then with the steep beams.
    pub fn each(&self, interval: Option<(f64, f64)>, mut f: impl FnMut(usize)) {
        match interval {
            Some((lo, width)) if width < TWO_PI && lo.is_finite() => {
                let lo = (lo + PI).rem_euclid(TWO_PI) - PI;
                let hi = lo + width;
                let s1 = self.phi.partition_point(|&p| p < lo);
                let e1 = self.phi.partition_point(|&p| p <= hi.min(PI));
                self.order[s1..e1.max(s1)].iter().for_each(|&i| f(i));
                if hi > PI {
                    let e2 = self.phi.partition_point(|&p| p <= hi - TWO_PI).min(s1);
                    self.order[..e2].iter().for_each(|&i| f(i));
                }
            }
            _ => self.order.iter().for_each(|&i| f(i)),
        }
        self.steep.iter().for_each(|&i| f(i));
    }
}

fn angle(x: f64, y: f64) -> f64 {
    y.atan2(x)
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TWO_PI) - PI
}

/// The azimuth interval (lo, width) of the segment from (x0, y0) along (ex, ey).
pub fn wall_interval(br: &Broad, x0: f64, y0: f64, ex: f64, ey: f64) -> Option<(f64, f64)> {
    let (ax, ay) = (x0 - br.cx, y0 - br.cy);
    let (bx, by) = (ax + ex, ay + ey);
    let (a0, a1) = (angle(ax, ay), angle(bx, by));
    let delta = wrap(a1 - a0);
    let len2 = (ex * ex + ey * ey).max(1e-300);
    let s = (-(ax * ex + ay * ey) / len2).clamp(0.0, 1.0);
    let pad = br.pad((ax + s * ex).hypot(ay + s * ey))?;
    Some((a0 + delta.min(0.0) - pad, delta.abs() + 2.0 * pad))
}

/// The azimuth interval of a box from its corners (4 x 2) and its plan distance.
pub fn box_interval(br: &Broad, corners: &[f64], dist: f64) -> Option<(f64, f64)> {
    let pad = br.pad(dist)?;
    let (mut cx, mut cy) = (0.0, 0.0);
    for k in 0..4 {
        cx += corners[2 * k] * 0.25;
        cy += corners[2 * k + 1] * 0.25;
    }
    let reference = angle(cx - br.cx, cy - br.cy);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..4 {
        let a = wrap(angle(corners[2 * k] - br.cx, corners[2 * k + 1] - br.cy) - reference);
        lo = lo.min(a);
        hi = hi.max(a);
    }
    Some((reference + lo - pad, hi - lo + 2.0 * pad))
}

/// The azimuth interval of a pillar of `radius` at (x, y).
pub fn pillar_interval(br: &Broad, x: f64, y: f64, radius: f64) -> Option<(f64, f64)> {
    let (rx, ry) = (x - br.cx, y - br.cy);
    let r = rx.hypot(ry);
    let pad = br.pad(r - radius)?;
    let half = (radius / r.max(1e-300)).min(1.0).asin();
    Some((angle(rx, ry) - half - pad, 2.0 * half + 2.0 * pad))
}

//! Whether the vehicle's cylinder is clear of everything in a world by a margin: the plant's
//! kernel takes a step only when it is (harness/world/collision.py decides every step that is
//! not, in Python, so no contact is ever judged here). The test is conservative: any doubt,
//! a NaN included, is "not clear".

use crate::hits::Scene;

/// Clear means farther than this (m) from touching anything: far above any rounding
/// difference between this test and the exact one.
const MARGIN_M: f64 = 1e-3;
const FLOOR_TOLERANCE_M: f64 = 0.02; // collision.py FLOOR_TOLERANCE_M

/// `v >= bound`, false for a NaN: the only way a test here says "clear".
fn beyond(v: f64, bound: f64) -> bool {
    v >= bound
}

fn z_apart(bottom: f64, top: f64, lo: f64, hi: f64) -> bool {
    bottom >= hi + MARGIN_M || top <= lo - MARGIN_M
}

/// Whether a cylinder of `radius` and `height` standing at `pos` is clear of `scene`.
pub fn clear(scene: &Scene, pos: [f64; 3], radius: f64, height: f64) -> bool {
    let [x, y, lo] = pos;
    let hi = lo + height;
    if !(x.is_finite() && y.is_finite() && lo.is_finite() && hi.is_finite()) {
        return false;
    }
    let w = scene.w;
    if !(beyond(lo, w.floor_m - FLOOR_TOLERANCE_M + MARGIN_M) && beyond(w.ceiling_m - MARGIN_M, hi))
    {
        return false;
    }
    let reach = radius + MARGIN_M;
    let [x0, y0, ex, ey, zb, zt] = scene.wall;
    for k in 0..x0.len() {
        if z_apart(zb[k], zt[k], lo, hi) {
            continue;
        }
        let (ax, ay) = (x - x0[k], y - y0[k]);
        let len2 = ex[k] * ex[k] + ey[k] * ey[k];
        let s = if len2 > 0.0 {
            ((ax * ex[k] + ay * ey[k]) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (dx, dy) = (ax - s * ex[k], ay - s * ey[k]);
        if !beyond(dx * dx + dy * dy, reach * reach) {
            return false;
        }
    }
    for k in 0..w.n_boxes {
        if z_apart(scene.box_z[2 * k], scene.box_z[2 * k + 1], lo, hi) {
            continue;
        }
        let (rx, ry) = (x - scene.box_center[2 * k], y - scene.box_center[2 * k + 1]);
        let (c, s) = (scene.box_cs[2 * k], scene.box_cs[2 * k + 1]);
        let du = ((c * rx + s * ry).abs() - scene.box_half[2 * k]).max(0.0);
        let dv = ((-s * rx + c * ry).abs() - scene.box_half[2 * k + 1]).max(0.0);
        if !beyond(du * du + dv * dv, reach * reach) {
            return false;
        }
    }
    for k in 0..w.n_pillars {
        if z_apart(scene.pil_z[2 * k], scene.pil_z[2 * k + 1], lo, hi) {
            continue;
        }
        let (rx, ry) = (x - scene.pil_center[2 * k], y - scene.pil_center[2 * k + 1]);
        let gap = (rx * rx + ry * ry).sqrt() - scene.pil_radius[k];
        if !beyond(gap, reach) {
            return false;
        }
    }
    true
}

//! The exact tests of one beam against one primitive, and the cast that keeps the nearest.
//!
//! Every formula is the numpy path's (harness/raycast.py `_hit_walls`, `_hit_boxes`,
//! `_hit_pillars`, the floor and ceiling in `_cast`) written for one pair, the same operations
//! in the same order. `np_min`/`np_max` are numpy's `minimum`/`maximum` (a NaN wins), so even
//! degenerate inputs give the same figures.

use crate::broad::{self, Broad};
use crate::{WorldC, NONE, RETURN, WEAK};

const EPS: f64 = 1e-9;

#[derive(Clone, Copy)]
pub struct Beam {
    pub ox: f64,
    pub oy: f64,
    pub oz: f64,
    pub dx: f64,
    pub dy: f64,
    pub dz: f64,
}

/// The world's columns as slices.
pub struct Scene<'a> {
    pub(crate) w: &'a WorldC,
    pub(crate) wall: [&'a [f64]; 6],
    pub(crate) wall_mat: &'a [i8],
    pub(crate) box_center: &'a [f64],
    pub(crate) box_half: &'a [f64],
    pub(crate) box_cs: &'a [f64],
    pub(crate) box_z: &'a [f64],
    pub(crate) box_corners: &'a [f64],
    pub(crate) box_mat: &'a [i8],
    pub(crate) pil_center: &'a [f64],
    pub(crate) pil_radius: &'a [f64],
    pub(crate) pil_z: &'a [f64],
    pub(crate) pil_mat: &'a [i8],
}

unsafe fn slice<'a, T>(p: *const T, n: usize) -> &'a [T] {
    if n == 0 {
        &[]
    } else {
        std::slice::from_raw_parts(p, n)
    }
}

impl<'a> Scene<'a> {
    /// # Safety
    /// The pointers of `w` must be valid for the lengths its counts give.
    pub unsafe fn borrow(w: &'a WorldC) -> Scene<'a> {
        let (nw, nb, np) = (w.n_walls, w.n_boxes, w.n_pillars);
        let cols = slice(w.wall_cols, 6 * nw);
        let col = |k: usize| &cols[k * nw..(k + 1) * nw];
        Scene {
            w,
            wall: [col(0), col(1), col(2), col(3), col(4), col(5)],
            wall_mat: slice(w.wall_mat, nw),
            box_center: slice(w.box_center, 2 * nb),
            box_half: slice(w.box_half, 2 * nb),
            box_cs: slice(w.box_cs, 2 * nb),
            box_z: slice(w.box_z, 2 * nb),
            box_corners: slice(w.box_corners, 8 * nb),
            box_mat: slice(w.box_mat, nb),
            pil_center: slice(w.pil_center, 2 * np),
            pil_radius: slice(w.pil_radius, np),
            pil_z: slice(w.pil_z, 2 * np),
            pil_mat: slice(w.pil_mat, np),
        }
    }
}

fn np_min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else if a <= b {
        a
    } else {
        b
    }
}

fn np_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else if a >= b {
        a
    } else {
        b
    }
}

fn hit_wall(s: &Scene, k: usize, b: &Beam) -> f64 {
    let [x0, y0, ex, ey, zb, zt] = s.wall.map(|c| c[k]);
    let (qx, qy) = (x0 - b.ox, y0 - b.oy);
    let denom = b.dx * ey - b.dy * ex;
    let t = (qx * ey - qy * ex) / denom;
    let sp = (qx * b.dy - qy * b.dx) / denom;
    let z = b.oz + t * b.dz;
    if t > EPS && (0.0..=1.0).contains(&sp) && (zb..=zt).contains(&z) {
        t
    } else {
        f64::INFINITY
    }
}

fn hit_box(s: &Scene, k: usize, b: &Beam) -> f64 {
    let (c, sn) = (s.box_cs[2 * k], s.box_cs[2 * k + 1]);
    let (rx, ry) = (b.ox - s.box_center[2 * k], b.oy - s.box_center[2 * k + 1]);
    let (ou, ov) = (c * rx + sn * ry, -sn * rx + c * ry);
    let (du, dv) = (c * b.dx + sn * b.dy, -sn * b.dx + c * b.dy);
    let (hu, hv) = (s.box_half[2 * k], s.box_half[2 * k + 1]);
    let (z0, z1) = (s.box_z[2 * k], s.box_z[2 * k + 1]);
    let (mut near, mut far) = (f64::NEG_INFINITY, f64::INFINITY);
    for (org, dirn, lo, hi) in [(ou, du, -hu, hu), (ov, dv, -hv, hv), (b.oz, b.dz, z0, z1)] {
        let dirn = if dirn.abs() < 1e-15 { 1e-15 } else { dirn };
        let (t1, t2) = ((lo - org) / dirn, (hi - org) / dirn);
        near = np_max(near, np_min(t1, t2));
        far = np_min(far, np_max(t1, t2));
    }
    if near <= far && near > EPS {
        near
    } else {
        f64::INFINITY
    }
}

fn hit_pillar(s: &Scene, k: usize, b: &Beam) -> f64 {
    let (rx, ry) = (b.ox - s.pil_center[2 * k], b.oy - s.pil_center[2 * k + 1]);
    let r = s.pil_radius[k];
    let (z0, z1) = (s.pil_z[2 * k], s.pil_z[2 * k + 1]);
    let a = b.dx * b.dx + b.dy * b.dy;
    let bq = rx * b.dx + ry * b.dy;
    let cq = rx * rx + ry * ry - r * r;
    let disc = bq * bq - a * cq;
    let t = (-bq - disc.sqrt()) / a;
    let z = b.oz + t * b.dz;
    let side_ok = a > 1e-18 && disc >= 0.0 && t > EPS && z >= z0 && z <= z1;
    let mut best = if side_ok { t } else { f64::INFINITY };
    for (zc, wanted) in [(z1, b.dz < 0.0), (z0, b.dz > 0.0)] {
        let tc = (zc - b.oz) / b.dz;
        let (px, py) = (rx + tc * b.dx, ry + tc * b.dy);
        let inside = px * px + py * py <= r * r;
        best = np_min(
            best,
            if wanted && tc > EPS && inside {
                tc
            } else {
                f64::INFINITY
            },
        );
    }
    best
}

/// Floor and ceiling: the nearest of the two (`_cast`'s first lines).
fn planes(w: &WorldC, b: &Beam) -> (f64, i8) {
    let (mut best, mut mat) = (f64::INFINITY, -1);
    if w.floor_mat != w.glass {
        let mut t = if b.dz < -EPS {
            (w.floor_m - b.oz) / b.dz
        } else {
            f64::INFINITY
        };
        if t <= EPS {
            t = f64::INFINITY;
        }
        best = np_min(best, t);
        if t.is_finite() && t == best {
            mat = w.floor_mat;
        }
    }
    if w.ceiling_mat != w.glass {
        let mut t = if b.dz > EPS {
            (w.ceiling_m - b.oz) / b.dz
        } else {
            f64::INFINITY
        };
        if t <= EPS {
            t = f64::INFINITY;
        }
        if t < best {
            best = t;
            mat = w.ceiling_mat;
        }
    }
    (best, mat)
}

/// The nearest primitive hit per beam: walls, then boxes, then pillars, each in the world's
/// order; of equal ranges the last one met wins (the numpy path's candidate order).
fn primitives(s: &Scene, beams: &[Beam], near: &mut [f64], near_mat: &mut [i8]) {
    let br = Broad::new(beams);
    let glass = s.w.glass;
    let mut offer = |i: usize, t: f64, m: i8| {
        if t.is_finite() && m != glass && t <= near[i] {
            near[i] = t;
            near_mat[i] = m;
        }
    };
    let [x0, y0, ex, ey, _, _] = s.wall;
    for k in 0..s.w.n_walls {
        let iv = broad::wall_interval(&br, x0[k], y0[k], ex[k], ey[k]);
        br.each(iv, |i| offer(i, hit_wall(s, k, &beams[i]), s.wall_mat[k]));
    }
    for k in 0..s.w.n_boxes {
        let (c, sn) = (s.box_cs[2 * k], s.box_cs[2 * k + 1]);
        let (rx, ry) = (br.cx - s.box_center[2 * k], br.cy - s.box_center[2 * k + 1]);
        let u = (c * rx + sn * ry).abs() - s.box_half[2 * k];
        let v = (-sn * rx + c * ry).abs() - s.box_half[2 * k + 1];
        let dist = u.max(0.0).hypot(v.max(0.0));
        let iv = broad::box_interval(&br, &s.box_corners[8 * k..8 * k + 8], dist);
        br.each(iv, |i| offer(i, hit_box(s, k, &beams[i]), s.box_mat[k]));
    }
    for k in 0..s.w.n_pillars {
        let (x, y) = (s.pil_center[2 * k], s.pil_center[2 * k + 1]);
        let iv = broad::pillar_interval(&br, x, y, s.pil_radius[k]);
        br.each(iv, |i| offer(i, hit_pillar(s, k, &beams[i]), s.pil_mat[k]));
    }
}

pub fn cast(
    s: &Scene,
    beams: &[Beam],
    max_range_m: f64,
    range: &mut [f64],
    class: &mut [i8],
    mat: &mut [i8],
) {
    let n = beams.len();
    let mut near = vec![f64::INFINITY; n];
    let mut near_mat = vec![-1i8; n];
    primitives(s, beams, &mut near, &mut near_mat);
    for i in 0..n {
        let (mut best, mut m) = planes(s.w, &beams[i]);
        if near[i] < best {
            best = near[i];
            m = near_mat[i];
        }
        if best > max_range_m {
            best = f64::INFINITY;
        }
        if !best.is_finite() {
            m = -1;
        }
        range[i] = best;
        mat[i] = m;
        class[i] = if !best.is_finite() {
            NONE
        } else if m == s.w.dark && best > s.w.dark_max_range_m {
            WEAK
        } else {
            RETURN
        };
    }
}

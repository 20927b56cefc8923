//! One scan's points with the direction of the surface through each, sorted into cells for the
//! nearest-neighbour search: what the points' turn (`heading/point_turn.rs`) and the surface
//! refinement (`refine.rs`) align a scan against (beyond the paper).

use crate::distance;
use crate::scan::BeamPoint;

/// Side of the cells the points are sorted into, metres.
const CELL_M: f64 = 0.25;

/// Neighbours in the scan farther apart than this span no surface, metres.
const SURFACE_GAP_M: f64 = 0.15;

/// How `Surfaces::build_fitted` fits each point's surface, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitParams {
    /// The points within this of a point (along the scan, on its surface) are fitted together.
    pub radius: f64,
    /// A fit is kept only where its variance across is under this share of that along it.
    pub straightness: f64,
    /// Points kept are at least this far apart along the scan.
    pub spacing: f64,
}

/// A scan's points in map orientation, relative to its vehicle position.
#[derive(Debug, Clone, Default)]
pub struct Surfaces {
    /// Sorted by cell (`cell_key`): the point and the normal of the surface through it.
    cells: Vec<(i64, [f64; 2], [f64; 2])>,
    /// Scratch: the scan in map orientation, and its running sums (`prefix_sums`).
    map: Vec<[f64; 2]>,
    sums: Vec<[f64; 5]>,
}

/// The cell of a point: its column and row in one key (ordered by column, then row, for rows
/// within 2^19 cells, 131 km, of the vehicle).
fn cell_key(col: i64, row: i64) -> i64 {
    col * (1 << 20) + row
}

fn cell_of(p: [f64; 2]) -> (i64, i64) {
    (
        (p[0] / CELL_M).floor() as i64,
        (p[1] / CELL_M).floor() as i64,
    )
}

/// `p` turned counter-clockwise by `psi`.
pub fn rot(psi: f64, p: [f64; 2]) -> [f64; 2] {
    let (s, c) = psi.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

impl Surfaces {
    /// Keep `points` (body frame, level) turned to heading `psi`; a point with no neighbour
    /// on its surface has no direction and is left out. Each normal is that of the line
    /// through the point and its nearest neighbours in the scan (those on the same surface).
    pub fn build(&mut self, points: &[BeamPoint], psi: f64) {
        self.cells.clear();
        self.map.clear();
        self.map.extend(points.iter().map(|b| rot(psi, b.p)));
        for i in 0..self.map.len() {
            let Some(n) = neighbour_normal(&self.map, i) else {
                continue;
            };
            let q = self.map[i];
            let (col, row) = cell_of(q);
            self.cells.push((cell_key(col, row), q, n));
        }
        // Unstable: a stable sort allocates its scratch every frame.
        self.cells.sort_unstable_by_key(|e| e.0);
    }

    /// As `build`, each normal fitted to the points around it (`FitParams`), kept only where
    /// they are straight and one point every `spacing` along the scan (a UTM-30LX's points a
    /// metre out are 4 mm apart: every one would add nothing but cost).
    pub fn build_fitted(&mut self, points: &[BeamPoint], psi: f64, fit: &FitParams) {
        self.cells.clear();
        self.map.clear();
        self.map.extend(points.iter().map(|b| rot(psi, b.p)));
        prefix_sums(&self.map, &mut self.sums);
        let map = &self.map;
        // Distances only compared with thresholds (`distance`: as `hypot` would, cheaper).
        let within = |a: [f64; 2], b: [f64; 2], r: f64| distance::lt(a[0] - b[0], a[1] - b[1], r);
        let beyond = |a: [f64; 2], b: [f64; 2], r: f64| distance::ge(a[0] - b[0], a[1] - b[1], r);
        // Each point's window: the points of its surface (no gap over SURFACE_GAP_M between
        // neighbours) within `radius`, both ends moving forward with the point.
        let (mut start, mut lo, mut hi) = (0, 0, 0);
        let mut last: Option<[f64; 2]> = None;
        for (i, &q) in map.iter().enumerate() {
            if i > 0 && beyond(map[i - 1], q, SURFACE_GAP_M) {
                start = i;
            }
            lo = lo.max(start);
            while beyond(map[lo], q, fit.radius) {
                lo += 1;
            }
            hi = hi.max(i);
            while hi + 1 < map.len()
                && within(map[hi + 1], map[hi], SURFACE_GAP_M)
                && within(map[hi + 1], q, fit.radius)
            {
                hi += 1;
            }
            if last.is_some_and(|l| within(l, q, fit.spacing)) {
                continue;
            }
            let Some((n, m)) = window_normal(&self.sums, (lo, i, hi), fit) else {
                continue;
            };
            last = Some(q);
            // The point moved onto its fit: the nearest of noisy points to another is one
            // whose noise moved it that way, and would pull the alignment to no motion.
            let off = n[0] * (q[0] - m[0]) + n[1] * (q[1] - m[1]);
            let on = [q[0] - off * n[0], q[1] - off * n[1]];
            let (col, row) = cell_of(on);
            self.cells.push((cell_key(col, row), on, n));
        }
        self.cells.sort_unstable_by_key(|e| e.0);
    }

    /// Every point kept and its surface's normal.
    pub fn iter(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        self.cells.iter().map(|&(_, q, n)| (q, n))
    }

    /// How many points are kept.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// How many of `points` (another scan's, relative to its vehicle), turned by `th` about
    /// that vehicle and moved by `t`, lie within `gate` of a point kept here: how much of that
    /// scan a pose puts on these surfaces.
    pub fn count_on(&self, points: &Surfaces, th: f64, t: [f64; 2], gate: f64) -> usize {
        let on = |q: [f64; 2]| {
            let x = rot(th, q);
            self.nearest([x[0] + t[0], x[1] + t[1]], gate).is_some()
        };
        points.iter().filter(|&(q, _)| on(q)).count()
    }

    /// The point nearest to `x` within `gate`: its squared distance, the point, its normal.
    pub fn nearest(&self, x: [f64; 2], gate: f64) -> Option<(f64, [f64; 2], [f64; 2])> {
        let (col, row) = cell_of(x);
        let reach = (gate / CELL_M).ceil() as i64;
        let mut best: Option<(f64, [f64; 2], [f64; 2])> = None;
        for c in col - reach..=col + reach {
            // The cells of one column are contiguous in the sorted order.
            let lo = self
                .cells
                .partition_point(|e| e.0 < cell_key(c, row - reach));
            let hi = self
                .cells
                .partition_point(|e| e.0 <= cell_key(c, row + reach));
            for &(_, q, n) in &self.cells[lo..hi] {
                let d2 = (q[0] - x[0]).powi(2) + (q[1] - x[1]).powi(2);
                if d2 < gate * gate && best.is_none_or(|b| d2 < b.0) {
                    best = Some((d2, q, n));
                }
            }
        }
        best
    }
}

/// The normal of the line through point `i`'s two neighbours in the scan (or it and the one
/// that lies on its surface).
fn neighbour_normal(map: &[[f64; 2]], i: usize) -> Option<[f64; 2]> {
    let q = map[i];
    let near = |j: usize| {
        map.get(j)
            .filter(|r| distance::lt(r[0] - q[0], r[1] - q[1], SURFACE_GAP_M))
            .copied()
    };
    let (a, b) = match (i.checked_sub(1).and_then(near), near(i + 1)) {
        (Some(a), Some(b)) => (a, b),
        (Some(a), None) => (a, q),
        (None, Some(b)) => (q, b),
        (None, None) => return None,
    };
    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
    if len <= 0.0 {
        return None;
    }
    Some([-(b[1] - a[1]) / len, (b[0] - a[0]) / len])
}

/// The running sums of a scan's points (x, y, xx, xy, yy), for each window's fit at once.
fn prefix_sums(map: &[[f64; 2]], sums: &mut Vec<[f64; 5]>) {
    sums.clear();
    let mut acc = [0.0; 5];
    sums.push(acc);
    for p in map {
        acc = [
            acc[0] + p[0],
            acc[1] + p[1],
            acc[2] + p[0] * p[0],
            acc[3] + p[0] * p[1],
            acc[4] + p[1] * p[1],
        ];
        sums.push(acc);
    }
}

/// The normal of the straightest of the window `lo..=hi` around point `i` and its two halves
/// that reach `radius` from the point, with a point on its line (the fit's mean). Near a corner
/// the whole window holds both walls and its fit bends (13 degrees 0.18 m from a right angle
/// with 3 cm of noise), yet passes a straightness test: the half on the point's own wall does
/// not bend. A bent normal would read the wall's points as a constraint along the wall, one
/// that pulls every alignment towards no motion along a corridor. None when no candidate has 4
/// points, spans the radius, and is straight (variance across under `straightness` of that
/// along).
fn window_normal(
    sums: &[[f64; 5]],
    (lo, i, hi): (usize, usize, usize),
    fit: &FitParams,
) -> Option<([f64; 2], [f64; 2])> {
    // A line `radius` long spreads by radius^2 / 12 along it (a half by a quarter of that).
    let full = fit.radius * fit.radius / 12.0;
    [(lo, hi, full), (lo, i, 0.25 * full), (i, hi, 0.25 * full)]
        .into_iter()
        .filter_map(|(a, b, min_along)| line_fit(sums, a, b, min_along))
        // The least scattered across (per point: a straight line's is the noise, whatever its
        // length), then straight enough for its length.
        .min_by(|x, y| x.2[0].total_cmp(&y.2[0]))
        .filter(|&(_, _, [_, bent])| bent <= fit.straightness)
        .map(|(n, m, _)| (n, m))
}

/// The normal of the line fitted to points `lo..=hi` (running sums `sums`), the fit's mean, and
/// its variance across per point and across over along; None for fewer than 4 points or a
/// variance along under `min_along` (metres squared, per point).
fn line_fit(
    sums: &[[f64; 5]],
    lo: usize,
    hi: usize,
    min_along: f64,
) -> Option<([f64; 2], [f64; 2], [f64; 2])> {
    if hi < lo + 3 {
        return None;
    }
    let (a, b) = (sums[lo], sums[hi + 1]);
    let k = (hi + 1 - lo) as f64;
    let m = [(b[0] - a[0]) / k, (b[1] - a[1]) / k];
    let sxx = (b[2] - a[2]) - k * m[0] * m[0];
    let sxy = (b[3] - a[3]) - k * m[0] * m[1];
    let syy = (b[4] - a[4]) - k * m[1] * m[1];
    // The direction of most spread; the normal across it.
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (s, c) = theta.sin_cos();
    let along = c * c * sxx + 2.0 * c * s * sxy + s * s * syy;
    if along < min_along * k || along <= 0.0 {
        return None;
    }
    let across = (sxx + syy - along).max(0.0);
    Some(([-s, c], m, [across / k, across / along]))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Points every 5 mm along `a` to `b` (world frame), seen from `pos` at no heading, each
    /// moved off the surface by up to `noise` metres (a fixed sequence, no randomness).
    pub(crate) fn along(a: [f64; 2], b: [f64; 2], pos: [f64; 2], noise: f64) -> Vec<BeamPoint> {
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let n = [-(b[1] - a[1]) / len, (b[0] - a[0]) / len];
        let k = (len / 0.005) as usize;
        (0..k)
            .map(|i| {
                let s = i as f64 / k as f64;
                let e = noise * ((i * 7919 % 13) as f64 / 6.0 - 1.0);
                let p = [
                    a[0] + s * (b[0] - a[0]) + e * n[0] - pos[0],
                    a[1] + s * (b[1] - a[1]) + e * n[1] - pos[1],
                ];
                BeamPoint {
                    p,
                    range: p[0].hypot(p[1]),
                    index: i,
                }
            })
            .collect()
    }

    fn fit() -> FitParams {
        FitParams {
            radius: 0.25,
            straightness: 0.2,
            spacing: 0.05,
        }
    }

    #[test]
    fn fitted_normals_follow_each_noisy_wall_up_to_its_corner() {
        // A wall along x at y = 1 with 3 cm noise, turning a right-angle corner at x = 1.
        let mut pts = along([-1.0, 1.0], [1.0, 1.0], [0.0; 2], 0.03);
        pts.extend(along([1.0, 1.0], [1.0, -1.0], [0.0; 2], 0.03));
        let mut s = Surfaces::default();
        s.build_fitted(&pts, 0.0, &fit());
        let kept: Vec<_> = s.iter().collect();
        assert!(kept.len() > 40, "{} points kept", kept.len());
        for (q, n) in &kept {
            // Each wall's normal up to 5 cm from the corner (the corner's own points may take
            // either wall's).
            if q[0] < 0.95 {
                assert!(n[1].abs() > 0.99, "normal {n:?} at {q:?} on the first wall");
            } else if q[1] < 0.95 {
                assert!(
                    n[0].abs() > 0.99,
                    "normal {n:?} at {q:?} on the second wall"
                );
            }
        }
        // Thinned: nothing kept closer than the spacing to the point before it along the scan.
        assert!(kept.len() < pts.len() / 5);
    }

    #[test]
    fn nearest_is_the_closest_within_the_gate() {
        let mut s = Surfaces::default();
        s.build_fitted(&along([0.0, 1.0], [2.0, 1.0], [0.0; 2], 0.0), 0.0, &fit());
        let (d2, q, _) = s.nearest([1.02, 1.1], 0.3).expect("a point near");
        assert!((d2.sqrt() - 0.1).abs() < 0.03 && (q[0] - 1.02).abs() < 0.03);
        assert_eq!(s.nearest([1.0, 1.5], 0.3), None, "0.5 m off, gate 0.3 m");
    }
}

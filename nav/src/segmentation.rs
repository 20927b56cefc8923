//! Step 2 (docs/METHOD.md section 5): break the ordered points at range jumps, split each cluster
//! recursively at the point farthest from its chord, merge adjacent collinear segments, drop
//! the ones with too few points or too short. Output: fitted lines in scan order.

use crate::config::Config;
use crate::distance;
use crate::line_fit::{fit_line, Line};
use crate::modop::paper_mod;
use crate::scan::BeamPoint;
use std::f64::consts::PI;

/// More dropped beams than this between two kept points break a cluster whatever the distance:
/// the surface between them is unknown.
pub const MAX_INDEX_GAP: usize = 4;

/// Segmentation thresholds in the units the code uses (radians, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegParams {
    pub jump_base: f64,
    pub jump_per_m: f64,
    pub split: f64,
    pub split_per_m: f64,
    pub merge_angle: f64,
    pub merge_offset: f64,
    pub min_points: usize,
    pub min_length: f64,
}

impl SegParams {
    pub fn from_config(c: &Config) -> Self {
        SegParams {
            jump_base: c.jump_base_m,
            jump_per_m: c.jump_per_m,
            split: c.split_threshold_m,
            split_per_m: c.split_per_m,
            merge_angle: c.merge_angle_deg.to_radians(),
            merge_offset: c.merge_offset_m,
            min_points: c.min_segment_points,
            min_length: c.min_segment_length_m,
        }
    }
}

impl SegParams {
    /// Split threshold at `range`: range noise grows with range (UTM-30LX: 30 mm to 10 m, 50 mm
    /// beyond; URG-04LX: 1 % of range), and a threshold below ~4 sigma splits straight walls.
    pub fn split_at(&self, range: f64) -> f64 {
        self.split + self.split_per_m * range
    }
}

/// Neighbours farther apart than a threshold that grows with range (beam spacing does) are a jump.
pub fn is_jump(a: &BeamPoint, b: &BeamPoint, sp: &SegParams) -> bool {
    let gap_max = sp.jump_base + sp.jump_per_m * a.range.max(b.range);
    distance::gt(a.p[0] - b.p[0], a.p[1] - b.p[1], gap_max)
}

/// Split-and-merge over all clusters of `pts`; fitted lines go to `out` in scan order.
pub fn split_and_merge(pts: &[BeamPoint], sp: &SegParams, out: &mut Vec<Line>) {
    out.clear();
    let mut start = 0;
    let mut cluster = 0;
    for i in 1..=pts.len() {
        let brk = i == pts.len()
            || pts[i].index - pts[i - 1].index > MAX_INDEX_GAP
            || is_jump(&pts[i - 1], &pts[i], sp);
        if brk {
            if i - start >= sp.min_points {
                split(pts, start, i, cluster, sp, out);
            }
            start = i;
            cluster += 1;
        }
    }
    merge(pts, sp, out);
    out.retain(|l| l.end - l.start >= sp.min_points && l.length >= sp.min_length);
}

/// Recursive split of `start..end` at the point of largest distance to the chord. The split
/// point goes to both halves: it lies on both lines at a corner.
fn split(
    pts: &[BeamPoint],
    start: usize,
    end: usize,
    cluster: usize,
    sp: &SegParams,
    out: &mut Vec<Line>,
) {
    let (a, b) = (pts[start].p, pts[end - 1].p);
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let len = ex.hypot(ey);
    let mut worst = (0.0, start);
    if len > 1e-9 && end - start > 2 {
        for (k, q) in pts.iter().enumerate().take(end - 1).skip(start + 1) {
            let dev = ((q.p[0] - a[0]) * ey - (q.p[1] - a[1]) * ex).abs() / len;
            if dev > worst.0 {
                worst = (dev, k);
            }
        }
    }
    if worst.0 > sp.split_at(pts[worst.1].range) {
        split(pts, start, worst.1 + 1, cluster, sp, out);
        split(pts, worst.1, end, cluster, sp, out);
    } else {
        out.push(fit_line(pts, start, end, cluster));
    }
}

/// Merge neighbours of one cluster that are the same line: the split may cut a noisy wall, or
/// leave a sliver next to a corner when the chord's farthest point is not the corner itself.
/// Two segments merge when nearly collinear or when their union would not have been split.
fn merge(pts: &[BeamPoint], sp: &SegParams, lines: &mut Vec<Line>) {
    if lines.is_empty() {
        return;
    }
    let mut w = 0;
    for r in 1..lines.len() {
        let (l, m) = (lines[w], lines[r]);
        let same = l.cluster == m.cluster && m.start <= l.end && {
            let da = paper_mod(l.a - m.a, 2.0 * PI);
            da.abs() < sp.merge_angle && (l.d - m.d).abs() < sp.merge_offset
        };
        let adjacent = l.cluster == m.cluster && m.start <= l.end;
        if same || adjacent {
            let f = fit_line(pts, l.start, m.end, l.cluster);
            let thr = sp.split_at(pts[l.start].range.max(pts[m.end - 1].range));
            if f.max_dev < thr || (same && f.rms < 0.5 * thr) {
                lines[w] = f;
                continue;
            }
        }
        w += 1;
        lines[w] = m;
    }
    lines.truncate(w + 1);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::lines::{extract_features, FeatureKind, FeatureParams};
    use crate::scan::synth::{Pose, World};
    use crate::scan::{scan_to_points, Plane, Projection, ScanGeometry};

    fn points_of(world: &World, pose: &Pose, noise: f64) -> Vec<BeamPoint> {
        let c = Config::default();
        let g = ScanGeometry::utm30lx();
        let scan = world.scan(&g, &c.horizontal_mount, pose, 0.0, noise, 7);
        let proj = Projection::new(&c.horizontal_mount, 0.0, 0.0, Plane::Xy, c.dmin_m, c.dmax_m);
        let mut out = Vec::new();
        scan_to_points(
            &g,
            &scan,
            &proj,
            &mut crate::scan::BeamTable::default(),
            &mut out,
        );
        out
    }

    #[test]
    fn empty_room_gives_its_walls_and_corners() {
        let mut w = World {
            ceiling_m: 3.0,
            ..World::default()
        };
        w.add_box([0.0, 0.0], [8.0, 5.0]);
        // At (2, 2.5) facing +x the 270 degree view reaches all four corners; the wall behind
        // (x = 0) shows as two short pieces at the scan's borders.
        let pose = Pose {
            x: 2.0,
            y: 2.5,
            z: 1.0,
            ..Pose::default()
        };
        // 30 mm: the UTM-30LX data sheet's accuracy, as the emulator adds it.
        let pts = points_of(&w, &pose, 0.03);
        let c = Config::default();
        let sp = SegParams::from_config(&c);
        let mut lines = Vec::new();
        split_and_merge(&pts, &sp, &mut lines);
        let want = [(0.0, 6.0), (90.0, 2.5), (180.0, 2.0), (-90.0, 2.5)];
        for (a, d) in want {
            let hit = lines.iter().any(|l| {
                paper_mod(l.a - f64::to_radians(a), 2.0 * PI).abs() < 0.05 && (l.d - d).abs() < 0.03
            });
            assert!(hit, "wall a={a} d={d} not found in {lines:?}");
        }
        assert_eq!(lines.len(), 5, "{lines:?}");
        let mut feats = Vec::new();
        extract_features(
            &pts,
            &lines,
            &sp,
            &FeatureParams::from_config(&c),
            &mut feats,
        );
        let corners: Vec<_> = feats
            .iter()
            .filter(|f| f.kind == FeatureKind::Corner)
            .collect();
        for want in [[6.0, 2.5], [6.0, -2.5], [-2.0, 2.5], [-2.0, -2.5]] {
            assert!(
                corners
                    .iter()
                    .any(|f| (f.p[0] - want[0]).hypot(f.p[1] - want[1]) < 0.05),
                "corner {want:?} missing: {corners:?}"
            );
        }
        // the scan border end points are flagged
        assert!(feats
            .iter()
            .filter(|f| f.kind == FeatureKind::EndPoint)
            .all(|f| f.occluded));
    }

    #[test]
    fn box_in_front_casts_occlusion_edges() {
        let mut w = World {
            ceiling_m: 3.0,
            ..World::default()
        };
        w.add_box([0.0, -5.0], [10.0, 5.0]);
        w.add_box([3.0, -0.5], [3.4, 0.5]); // pillar in front
        let pose = Pose {
            x: 1.0,
            y: 0.0,
            z: 1.0,
            ..Pose::default()
        };
        let pts = points_of(&w, &pose, 0.0);
        let c = Config::default();
        let sp = SegParams::from_config(&c);
        let mut lines = Vec::new();
        split_and_merge(&pts, &sp, &mut lines);
        let mut feats = Vec::new();
        extract_features(
            &pts,
            &lines,
            &sp,
            &FeatureParams::from_config(&c),
            &mut feats,
        );
        // Pillar face x=3 from y -0.5..0.5: its end points are physical (background is farther).
        for y in [-0.5, 0.5] {
            let f = feats
                .iter()
                .find(|f| (f.p[0] - 2.0).hypot(f.p[1] - y) < 0.03)
                .unwrap_or_else(|| panic!("pillar edge {y} missing: {feats:?}"));
            assert!(!f.occluded);
        }
        // The far wall x=10 behind the pillar ends where the pillar's shadow starts: occluded.
        let shadow: Vec<_> = feats
            .iter()
            .filter(|f| (f.p[0] - 9.0).abs() < 0.05 && f.p[1].abs() < 3.0)
            .collect();
        assert!(
            !shadow.is_empty() && shadow.iter().all(|f| f.occluded),
            "{shadow:?}"
        );
    }
}

//! Step 8 (docs/METHOD.md section 5): height from the vertical scanner.
//!
//! The scan plane is the body x-z plane (CONTRACT.md mount rpy (90, 90, 0): beam theta points
//! along (sin t, 0, -cos t)). Points go through the mount into the body frame and through roll
//! and pitch into a gravity-aligned frame, then split-and-merge in its x-z plane. Near-horizontal
//! lines below the vehicle are floor candidates; the farthest group wins and the longest of it is
//! the floor, so a table or sill (nearer) loses as long as some floor is in view. The mount
//! offset is included in the transform, so the line's distance is the body origin's height.

use crate::config::{Config, Mount};
use crate::lines::Line;
use crate::modop::paper_mod;
use crate::scan::{scan_to_points, BeamPoint, BeamTable, Plane, Projection, Scan, ScanGeometry};
use crate::segmentation::{split_and_merge, SegParams};
use std::f64::consts::{FRAC_PI_2, TAU};

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeightResult {
    /// Height of the body origin above the floor, metres (valid when `ok`).
    pub height: f64,
    /// False when no floor line was found.
    pub ok: bool,
    /// Length of the floor line used, metres.
    pub floor_length: f64,
    /// The height came from a table top or sill of known height, the floor being out of view.
    pub from_surface: bool,
    /// Distance of the ceiling above the body origin, metres, when a ceiling line is in view.
    pub ceiling: Option<f64>,
}

/// Most horizontal surfaces (table tops, sills) whose height above the floor is remembered.
const MAX_SURFACES: usize = 8;
/// A ceiling line must lie this far above the body origin, metres (on the ground the floor
/// itself, fitted through the scanner's origin, may show its normal up).
const MIN_CEILING_M: f64 = 0.5;
/// Two surfaces within this of each other are one, metres.
const SURFACE_MERGE_M: f64 = 0.05;

/// A horizontal line's depth below the body origin: its midpoint's, not its Hesse d (a short
/// piece tilted by a degree or two far out, next to a wall foot, has a d well beyond the
/// floor's).
fn depth(l: &Line) -> f64 {
    -0.5 * (l.p0[1] + l.p1[1])
}

pub struct HeightEstimator {
    geom: ScanGeometry,
    mount: Mount,
    seg: SegParams,
    dmin: f64,
    dmax: f64,
    max_tilt: f64,
    group: f64,
    min_length: f64,
    jump: f64,
    max_vz: f64,
    table: BeamTable,
    pts: Vec<BeamPoint>,
    lines: Vec<Line>,
    /// Last accepted height and its scan time.
    last: Option<(f64, f64)>,
    /// Heights above the floor of the horizontal surfaces seen together with the floor.
    surfaces: Vec<(f64, u32)>,
}

impl HeightEstimator {
    pub fn new(cfg: &Config, geom: ScanGeometry) -> Self {
        HeightEstimator {
            geom,
            mount: cfg.vertical_mount,
            seg: SegParams::from_config(cfg),
            dmin: cfg.dmin_m,
            dmax: cfg.dmax_m,
            max_tilt: cfg.floor_max_tilt_deg.to_radians(),
            group: cfg.floor_group_m,
            min_length: cfg.floor_min_length_m,
            jump: cfg.floor_jump_m,
            max_vz: cfg.max_speed_z_mps,
            table: BeamTable::default(),
            pts: Vec::with_capacity(geom.amax.saturating_sub(geom.amin) as usize + 1),
            lines: Vec::with_capacity(32),
            last: None,
            surfaces: Vec::with_capacity(MAX_SURFACES),
        }
    }

    /// The floor lines of the last scan are in `lines()`; this returns the height.
    /// `roll`, `pitch`: MAVLink (NED/FRD) attitude, radians.
    ///
    /// Beyond the paper: the floor cannot come nearer faster than the vehicle can descend. A
    /// farthest horizontal line well above the last height is a table top or a sill with the
    /// floor out of view (a row of tables leaves only narrow gaps): the height is then that
    /// surface's depth plus its height above the floor, learned while both were in view, or
    /// unknown (`ok` false) when no known surface fits.
    pub fn process(&mut self, scan: &Scan, roll: f64, pitch: f64) -> HeightResult {
        let proj = Projection::new(&self.mount, roll, pitch, Plane::Xz, self.dmin, self.dmax);
        scan_to_points(&self.geom, scan, &proj, &mut self.table, &mut self.pts);
        split_and_merge(&self.pts, &self.seg, &mut self.lines);
        let ceiling = self.ceiling();
        let none = HeightResult {
            ceiling,
            ..HeightResult::default()
        };
        let Some(floor) = self.floor_line() else {
            return none;
        };
        let t = scan.timestamp_s;
        let h = depth(&floor);
        match self.last {
            Some((last, at)) if h < last - self.window(t, at) => {
                // The floor is out of view: a known surface at the right depth gives the height.
                self.height_from_surface(t, last, at)
                    .map_or(none, |(hs, len)| HeightResult {
                        height: hs,
                        ok: true,
                        floor_length: len,
                        from_surface: true,
                        ceiling,
                    })
            }
            _ => {
                if h > 0.0 {
                    self.last = Some((h, t));
                    self.learn_surfaces(h);
                }
                HeightResult {
                    height: h,
                    ok: h > 0.0,
                    floor_length: floor.length,
                    from_surface: false,
                    ceiling,
                }
            }
        }
    }

    /// Candidates for the floor: normal pointing down (a = -90 degrees in the x-z plane), long
    /// enough.
    fn floorish(&self, l: &Line) -> bool {
        paper_mod(l.a + FRAC_PI_2, TAU).abs() < self.max_tilt && l.length >= self.min_length
    }

    /// The ceiling: the lowest horizontal line above with its normal pointing up.
    fn ceiling(&self) -> Option<f64> {
        let (max_tilt, min_length) = (self.max_tilt, self.min_length);
        self.lines
            .iter()
            .filter(|l| paper_mod(l.a - FRAC_PI_2, TAU).abs() < max_tilt && l.length >= min_length)
            .map(|l| -depth(l))
            .filter(|&e| e > MIN_CEILING_M)
            .reduce(f64::min)
    }

    /// The longest of the farthest group of floor candidates.
    fn floor_line(&self) -> Option<Line> {
        let farthest = self
            .lines
            .iter()
            .filter(|l| self.floorish(l))
            .map(depth)
            .reduce(f64::max)?;
        self.lines
            .iter()
            .filter(|l| self.floorish(l))
            .filter(|l| depth(l) >= farthest - self.group)
            .reduce(|a, b| if b.length > a.length { b } else { a })
            .copied()
    }

    /// How far the height may have changed since the last accepted one, at `at`.
    fn window(&self, t: f64, at: f64) -> f64 {
        let dt = if t.is_finite() && t > at { t - at } else { 0.0 };
        self.jump + self.max_vz * dt
    }

    /// The floor out of view: the height from a floor candidate that is a known surface,
    /// the one nearest the last height `last` (accepted at `at`); its height and length.
    fn height_from_surface(&mut self, t: f64, last: f64, at: f64) -> Option<(f64, f64)> {
        let w = self.window(t, at);
        let best = self
            .lines
            .iter()
            .filter(|l| self.floorish(l))
            .flat_map(|l| {
                self.surfaces
                    .iter()
                    .map(move |&(s, _)| (depth(l) + s, l.length))
            })
            .filter(|&(hs, _)| (hs - last).abs() < w)
            .min_by(|a, b| (a.0 - last).abs().total_cmp(&(b.0 - last).abs()));
        match best {
            Some((hs, len)) if hs > 0.0 => {
                self.last = Some((hs, t));
                Some((hs, len))
            }
            _ => None,
        }
    }

    /// Remember the heights above the floor (at depth `floor`) of the other horizontal lines.
    fn learn_surfaces(&mut self, floor: f64) {
        let (max_tilt, min_length) = (self.max_tilt, self.min_length);
        let min_offset = self.group.max(SURFACE_MERGE_M) + SURFACE_MERGE_M;
        for l in &self.lines {
            if !(paper_mod(l.a + FRAC_PI_2, TAU).abs() < max_tilt && l.length >= min_length) {
                continue;
            }
            let above = floor + 0.5 * (l.p0[1] + l.p1[1]);
            if above < min_offset {
                continue;
            }
            match self
                .surfaces
                .iter_mut()
                .find(|(s, _)| (*s - above).abs() < SURFACE_MERGE_M)
            {
                Some((s, n)) => {
                    // running mean, with a memory of a few dozen sightings
                    *n = (*n + 1).min(32);
                    *s += (above - *s) / *n as f64;
                }
                None => {
                    if self.surfaces.len() == MAX_SURFACES {
                        // forget the least seen
                        if let Some(k) =
                            (0..self.surfaces.len()).min_by_key(|&k| self.surfaces[k].1)
                        {
                            self.surfaces.swap_remove(k);
                        }
                    }
                    self.surfaces.push((above, 1));
                }
            }
        }
    }

    /// Seconds per revolution of the vertical scanner.
    pub fn period(&self) -> f64 {
        self.geom.scan_period_s
    }

    /// Lines of the last vertical scan (gravity-aligned x-z plane).
    pub fn lines(&self) -> &[Line] {
        &self.lines
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scan::synth::{Pose, Table, World};

    fn room() -> World {
        let mut w = World {
            ceiling_m: 2.6,
            ..World::default()
        };
        w.add_box([0.0, 0.0], [10.0, 6.0]);
        w
    }

    fn height_at(w: &World, pose: Pose) -> HeightResult {
        let cfg = Config::default();
        let g = ScanGeometry::urg04lx();
        let scan = w.scan(&g, &cfg.vertical_mount, &pose, 0.0, 0.02, 3);
        // the synthetic pose is FLU; the estimator takes MAVLink angles (pitch sign flipped)
        HeightEstimator::new(&cfg, g).process(&scan, pose.roll, -pose.pitch)
    }

    #[test]
    fn level_and_tilted_over_the_floor() {
        let w = room();
        for (h, roll, pitch) in [(1.0, 0.0, 0.0), (1.5, 0.1, -0.15), (0.4, -0.12, 0.2)] {
            let r = height_at(
                &w,
                Pose {
                    x: 4.0,
                    y: 3.0,
                    z: h,
                    roll,
                    pitch,
                    yaw: 0.3,
                },
            );
            assert!(
                r.ok && (r.height - h).abs() < 0.01,
                "h={h} roll={roll} pitch={pitch}: {r:?}"
            );
        }
    }

    #[test]
    fn table_below_loses_to_the_floor() {
        let mut w = room();
        w.tables.push(Table {
            min: [3.5, 2.0],
            max: [4.5, 4.0],
            height_m: 0.75,
        });
        let r = height_at(
            &w,
            Pose {
                x: 4.0,
                y: 3.0,
                z: 1.2,
                ..Pose::default()
            },
        );
        assert!(r.ok && (r.height - 1.2).abs() < 0.01, "{r:?}");
    }

    #[test]
    fn no_floor_in_view() {
        // Nothing below within range (a shaft): only walls, no floor line.
        let mut w = World {
            ceiling_m: 100.0,
            ..World::default()
        };
        w.add_box([0.0, 0.0], [2.0, 2.0]);
        let r = height_at(
            &w,
            Pose {
                x: 1.0,
                y: 1.0,
                z: 50.0,
                ..Pose::default()
            },
        );
        assert!(!r.ok, "{r:?}");
    }
}

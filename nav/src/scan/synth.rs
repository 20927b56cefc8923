//! A small ray-caster that turns a floor plan and a pose into a `Scan` with a device's geometry,
//! for tests and benchmarks of the method without a device or the harness.

use super::{mat_vec, rot_zyx, Scan, ScanGeometry};
use crate::config::Mount;

/// A horizontal rectangle (a table top) at `height_m`.
#[derive(Debug, Clone, Copy)]
pub struct Table {
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub height_m: f64,
}

/// Walls from the floor (z = 0) to the ceiling, plus table tops.
#[derive(Debug, Clone, Default)]
pub struct World {
    pub walls: Vec<[[f64; 2]; 2]>,
    pub tables: Vec<Table>,
    pub ceiling_m: f64,
}

/// Vehicle pose in the world, FLU angles (roll, pitch about body x, y; yaw counter-clockwise).
#[derive(Debug, Clone, Copy, Default)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

impl World {
    /// Axis-aligned box walls.
    pub fn add_box(&mut self, min: [f64; 2], max: [f64; 2]) {
        let c = [min, [max[0], min[1]], max, [min[0], max[1]]];
        for i in 0..4 {
            self.walls.push([c[i], c[(i + 1) % 4]]);
        }
    }

    /// A 10 m x 6 m office (corner at the origin) with a pillar, a cabinet, a slanted
    /// partition (an outlier wall, not on the grid) and a table.
    pub fn office() -> World {
        let mut w = World {
            ceiling_m: 2.8,
            ..World::default()
        };
        w.add_box([0.0, 0.0], [10.0, 6.0]);
        w.add_box([6.0, 3.5], [6.6, 4.1]);
        w.add_box([1.0, 4.8], [2.6, 6.0]);
        w.walls.push([[8.0, 0.6], [9.2, 1.6]]);
        w.tables.push(Table {
            min: [3.0, 1.0],
            max: [4.5, 2.0],
            height_m: 0.75,
        });
        w
    }

    /// Distance along the unit 3-D ray from `o` in direction `d` to the nearest surface.
    pub fn cast(&self, o: [f64; 3], d: [f64; 3]) -> Option<f64> {
        let mut best = f64::INFINITY;
        for &[a, b] in &self.walls {
            // o + t d = a + s (b - a) in the plane
            let e = [b[0] - a[0], b[1] - a[1]];
            let den = d[0] * e[1] - d[1] * e[0];
            if den.abs() < 1e-12 {
                continue;
            }
            let w = [a[0] - o[0], a[1] - o[1]];
            let t = (w[0] * e[1] - w[1] * e[0]) / den;
            let s = (w[0] * d[1] - w[1] * d[0]) / den;
            let z = o[2] + t * d[2];
            if t > 1e-9 && (0.0..=1.0).contains(&s) && z >= 0.0 && z <= self.ceiling_m && t < best {
                best = t;
            }
        }
        let mut plane = |h: f64, inside: &dyn Fn(f64, f64) -> bool| {
            if d[2].abs() > 1e-12 {
                let t = (h - o[2]) / d[2];
                if t > 1e-9 && t < best && inside(o[0] + t * d[0], o[1] + t * d[1]) {
                    best = t;
                }
            }
        };
        plane(0.0, &|_, _| true);
        plane(self.ceiling_m, &|_, _| true);
        for tb in &self.tables {
            plane(tb.height_m, &|x, y| {
                x >= tb.min[0] && x <= tb.max[0] && y >= tb.min[1] && y <= tb.max[1]
            });
        }
        best.is_finite().then_some(best)
    }

    /// One scan of the scanner on `mount` at `pose`, every step from amin to amax, ranges
    /// with Gaussian noise of standard deviation `noise_m` (deterministic in `seed`), misses as error code 1.
    pub fn scan(
        &self,
        geom: &ScanGeometry,
        mount: &Mount,
        pose: &Pose,
        t: f64,
        noise_m: f64,
        seed: u64,
    ) -> Scan {
        self.swept_scan(geom, mount, &|_| *pose, t, noise_m, seed)
    }

    /// As `scan`, with each step cast from `pose_at(t + i / ares * period)` as a real sweep.
    pub fn swept_scan(
        &self,
        geom: &ScanGeometry,
        mount: &Mount,
        pose_at: &dyn Fn(f64) -> Pose,
        t: f64,
        noise_m: f64,
        seed: u64,
    ) -> Scan {
        let m = mount.rotation();
        let mut rng = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407)
            | 1;
        let mut ranges = Vec::with_capacity((geom.amax - geom.amin + 1) as usize);
        for step in geom.amin..=geom.amax {
            let pose = pose_at(t + step as f64 / geom.ares as f64 * geom.scan_period_s);
            let body = rot_zyx(pose.roll, pose.pitch, pose.yaw);
            let o = mat_vec(&body, mount.position_m);
            let o = [o[0] + pose.x, o[1] + pose.y, o[2] + pose.z];
            let th = geom.angle_of(step, 1, 0);
            let d = mat_vec(&body, mat_vec(&m, [th.cos(), th.sin(), 0.0]));
            // Gaussian noise by Box-Muller from two xorshift draws.
            let mut draw = || {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                ((rng >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            let (u1, u2) = (draw(), draw());
            let u = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            let v = match self.cast(o, d) {
                Some(r) => {
                    let mm = ((r + u * noise_m) * 1000.0).round();
                    if mm > geom.dmax_mm as f64 || mm < geom.dmin_mm as f64 {
                        1
                    } else {
                        mm as u32
                    }
                }
                None => 1,
            };
            ranges.push(v);
        }
        Scan {
            timestamp_s: t,
            first_step: geom.amin,
            cluster: 1,
            ranges_mm: ranges,
        }
    }
}

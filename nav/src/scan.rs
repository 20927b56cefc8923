//! SCIP scan geometry and raw scans. Step i lies at (i - afrt) * 2*pi / ares, counter-clockwise
//! seen from the sensor's top, 0 = sensor front.
//! Step 1 of the method (docs/METHOD.md section 5): raw ranges to points, with the airframe's tilt
//! taken out so a wall stays a line at its true horizontal distance.

use crate::config::Mount;

/// What the navigator learns from a scanner's PP reply (never hard-coded per model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanGeometry {
    pub dmin_mm: u32,
    pub dmax_mm: u32,
    pub ares: u32,
    pub amin: u32,
    pub amax: u32,
    pub afrt: u32,
    /// Seconds per revolution (60 / SCAN rpm).
    pub scan_period_s: f64,
}

/// One decoded scan: raw range values as the device sent them (values below dmin are error codes).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scan {
    /// Device timestamp, unwrapped, in seconds on the scanner's clock.
    pub timestamp_s: f64,
    pub first_step: u32,
    /// Cluster count (steps per value), >= 1.
    pub cluster: u32,
    pub ranges_mm: Vec<u32>,
}

impl ScanGeometry {
    /// Beam angle in radians of the value at `index` of a scan starting at `first_step` with `cluster`.
    pub fn angle_of(&self, first_step: u32, cluster: u32, index: usize) -> f64 {
        let c = cluster.max(1) as f64;
        // A cluster reports the group's steps; its angle is the group's centre.
        let step = first_step as f64 + index as f64 * c + (c - 1.0) / 2.0;
        (step - self.afrt as f64) * std::f64::consts::TAU / self.ares as f64
    }

    /// UTM-30LX as its PP reply gives it (the horizontal scanner).
    pub fn utm30lx() -> Self {
        ScanGeometry {
            dmin_mm: 23,
            dmax_mm: 30000,
            ares: 1440,
            amin: 0,
            amax: 1080,
            afrt: 540,
            scan_period_s: 0.025,
        }
    }

    /// URG-04LX as its PP reply gives it (the vertical scanner).
    pub fn urg04lx() -> Self {
        ScanGeometry {
            dmin_mm: 20,
            dmax_mm: 5600,
            ares: 1024,
            amin: 44,
            amax: 725,
            afrt: 384,
            scan_period_s: 0.1,
        }
    }
}

/// A kept beam as a point in the plane the method works in.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BeamPoint {
    /// Plane coordinates, metres (level body x, y for the horizontal scanner).
    pub p: [f64; 2],
    /// Distance from the plane's origin, metres (weights and jump thresholds use it).
    pub range: f64,
    /// Index of the value in the scan: a gap in indices means dropped beams.
    pub index: usize,
}

/// A 3x3 rotation, rows first.
pub type Mat3 = [[f64; 3]; 3];

pub fn mat_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

pub fn mat_vec(a: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

/// Rz(yaw) * Ry(pitch) * Rx(roll), radians: the ZYX convention of CONTRACT.md's mounts and of
/// body-to-world in FLU.
pub fn rot_zyx(roll: f64, pitch: f64, yaw: f64) -> Mat3 {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    let rx = [[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]];
    let ry = [[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]];
    let rz = [[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]];
    mat_mul(&rz, &mat_mul(&ry, &rx))
}

impl Mount {
    /// Body <- scanner rotation.
    pub fn rotation(&self) -> Mat3 {
        let [r, p, y] = self.rpy_deg;
        rot_zyx(r.to_radians(), p.to_radians(), y.to_radians())
    }
}

/// Level (gravity-aligned, yaw-free) <- body rotation from MAVLink attitude.
/// MAVLink gives FRD angles: roll right-wing-down positive, pitch nose-up positive. In FLU the
/// roll axis is the same and right-wing-down is left-wing-up, so roll keeps its sign; pitch is
/// about +y = left, where a positive angle lowers the nose, so pitch changes sign.
pub fn level_from_body(roll_ned: f64, pitch_ned: f64) -> Mat3 {
    rot_zyx(roll_ned, -pitch_ned, 0.0)
}

/// The plane a scan is projected into after rotation into the level frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plane {
    /// Level x, y: the horizontal scanner; walls are lines at their horizontal distance.
    Xy,
    /// Level x, z: the vertical scanner; the floor is a horizontal line below.
    Xz,
}

/// Unit beam directions of one scan layout (first step, cluster, count), cached: a sine and a
/// cosine per beam would be a third of a frame's time.
#[derive(Debug, Clone, Default)]
pub struct BeamTable {
    key: Option<(u32, u32, usize)>,
    /// cos, sin of the beam angle and the acquisition time after the scan's timestamp.
    dirs: Vec<[f64; 3]>,
}

impl BeamTable {
    /// (cos, sin, time) of every value's beam; recomputed only when the layout changes.
    /// The timestamp is the sweep's start at step 0 and step i is acquired i / ARES of a
    /// revolution later (SCIP: the timestamp line of a scan reply).
    pub fn dirs(&mut self, geom: &ScanGeometry, scan: &Scan) -> &[[f64; 3]] {
        let key = (scan.first_step, scan.cluster, scan.ranges_mm.len());
        if self.key != Some(key) {
            self.dirs.clear();
            self.dirs.extend((0..key.2).map(|i| {
                let a = geom.angle_of(scan.first_step, scan.cluster, i);
                let step = a * geom.ares as f64 / std::f64::consts::TAU + geom.afrt as f64;
                let (s, c) = a.sin_cos();
                [c, s, step / geom.ares.max(1) as f64 * geom.scan_period_s]
            }));
            self.key = Some(key);
        }
        &self.dirs
    }
}

/// How a scan's beams map into the plane the method works in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Level <- scanner rotation (tilt times mount).
    pub rot: Mat3,
    /// The mount position in the level frame (relative to the body origin).
    pub offset: [f64; 3],
    pub plane: Plane,
    /// Configured range clamps, metres, on top of the device's DMIN and DMAX.
    pub dmin_m: f64,
    pub dmax_m: f64,
    /// Points lower than this in the level frame are dropped (`-inf` keeps all).
    pub min_z: f64,
    /// Points higher than this in the level frame are dropped (`inf` keeps all): beams that
    /// hit the ceiling when the airframe tilts.
    pub max_z: f64,
    /// De-skew: yaw rate (counter-clockwise, rad/s) and velocity (level frame, m/s) of the
    /// vehicle during the sweep. Each beam is moved into the pose at the scan's timestamp.
    pub yaw_rate: f64,
    pub velocity: [f64; 2],
}

impl Projection {
    /// Through `mount` and the MAVLink roll and pitch into the level frame.
    pub fn new(
        mount: &Mount,
        roll_ned: f64,
        pitch_ned: f64,
        plane: Plane,
        dmin_m: f64,
        dmax_m: f64,
    ) -> Self {
        let level = level_from_body(roll_ned, pitch_ned);
        Projection {
            rot: mat_mul(&level, &mount.rotation()),
            offset: mat_vec(&level, mount.position_m),
            plane,
            dmin_m,
            dmax_m,
            min_z: f64::NEG_INFINITY,
            max_z: f64::INFINITY,
            yaw_rate: 0.0,
            velocity: [0.0; 2],
        }
    }
}

/// Step 1: raw ranges to points in the level frame, projected onto `plane`.
/// Values outside [dmin, dmax] of the device (error codes) or of the configured clamps are
/// dropped, and so are points below `min_z` or above `max_z` in the level frame (beams that hit
/// the floor or the ceiling).
pub fn scan_to_points(
    geom: &ScanGeometry,
    scan: &Scan,
    proj: &Projection,
    table: &mut BeamTable,
    out: &mut Vec<BeamPoint>,
) {
    out.clear();
    let Projection {
        rot,
        offset,
        plane,
        dmin_m,
        dmax_m,
        min_z,
        max_z,
        yaw_rate,
        velocity,
    } = *proj;
    let rot = &rot;
    let dirs = table.dirs(geom, scan);
    let lo = (geom.dmin_mm as f64 / 1000.0).max(dmin_m);
    let hi = (geom.dmax_mm as f64 / 1000.0).min(dmax_m);
    let deskew = yaw_rate != 0.0 || velocity != [0.0; 2];
    for (index, (&raw, &[c, s, dt])) in scan.ranges_mm.iter().zip(dirs).enumerate() {
        if raw < geom.dmin_mm || raw > geom.dmax_mm {
            continue; // SCIP error codes sit below DMIN
        }
        let r = raw as f64 / 1000.0;
        if r < lo || r > hi {
            continue;
        }
        let q = mat_vec(rot, [r * c, r * s, 0.0]);
        let mut q = [q[0] + offset[0], q[1] + offset[1], q[2] + offset[2]];
        if deskew {
            // The vehicle had turned by w*dt and moved by v*dt when this beam was taken.
            // Below 0.1 rad a third-order sine and cosine are exact to 1e-6 and much cheaper.
            let a = yaw_rate * dt;
            let (sa, ca) = if a.abs() < 0.1 {
                (a - a * a * a / 6.0, 1.0 - 0.5 * a * a)
            } else {
                a.sin_cos()
            };
            q = [
                ca * q[0] - sa * q[1] + velocity[0] * dt,
                sa * q[0] + ca * q[1] + velocity[1] * dt,
                q[2],
            ];
        }
        if q[2] < min_z || q[2] > max_z {
            continue;
        }
        let p = match plane {
            Plane::Xy => [q[0], q[1]],
            Plane::Xz => [q[0], q[2]],
        };
        out.push(BeamPoint {
            p,
            range: p[0].hypot(p[1]),
            index,
        });
    }
}

pub mod synth;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_follow_scip() {
        let g = ScanGeometry::utm30lx();
        assert_eq!(g.angle_of(0, 1, 540), 0.0);
        assert!((g.angle_of(0, 1, 900) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // cluster 3 from step 536: the second value covers 539..541, centre 540 = the front
        assert!(g.angle_of(536, 3, 1).abs() < 1e-12);
    }

    #[test]
    fn error_codes_and_clamps_are_dropped() {
        let g = ScanGeometry::utm30lx();
        let scan = Scan {
            timestamp_s: 0.0,
            first_step: 539,
            cluster: 1,
            ranges_mm: vec![1, 1000, 22, 40000, 50],
        };
        let mut out = Vec::new();
        let proj = Projection::new(
            &crate::config::Config::default().horizontal_mount,
            0.0,
            0.0,
            Plane::Xy,
            0.1,
            30.0,
        );
        let mut table = BeamTable::default();
        scan_to_points(&g, &scan, &proj, &mut table, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].index, 1);
        assert!((out[0].p[0] - 1.0).abs() < 1e-12 && out[0].p[1].abs() < 1e-12);
    }

    #[test]
    fn vertical_mount_points_down_and_forward() {
        let m = crate::config::Config::default().vertical_mount;
        let r = m.rotation();
        for t in [0.0f64, 0.7, std::f64::consts::FRAC_PI_2, -1.2] {
            let d = mat_vec(&r, [t.cos(), t.sin(), 0.0]);
            let want = [t.sin(), 0.0, -t.cos()];
            for k in 0..3 {
                assert!(
                    (d[k] - want[k]).abs() < 1e-12,
                    "theta {t}: {d:?} vs {want:?}"
                );
            }
        }
    }

    #[test]
    fn tilt_signs_follow_mavlink() {
        // Nose up (MAVLink pitch > 0): the forward beam rises in the level frame.
        let up = mat_vec(&level_from_body(0.0, 0.2), [1.0, 0.0, 0.0]);
        assert!(up[2] > 0.19 && (up[0] - 0.2f64.cos()).abs() < 1e-12);
        // Right wing down (MAVLink roll > 0): the left beam rises.
        let left = mat_vec(&level_from_body(0.2, 0.0), [0.0, 1.0, 0.0]);
        assert!(left[2] > 0.19);
    }
}

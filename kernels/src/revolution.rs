//! One revolution's whole path in one call: each beam's time from the sweep's start, its origin
//! and direction from the vehicle's history (`geometry::beam`), the direction made a unit vector,
//! the cast against the world (`hits::cast`) and the beam's distance and intensity
//! (`scan::beam`). It is the chain `ScanSampler.revolution` -> `ScannerView.cast` -> `cast_rays`
//! -> `_cast` -> `scan_codes` (emulators/scip/scan.py, harness/raycast.py) with nothing in
//! between: the same operations in the same order, so the figures are that chain's bit for bit.

use crate::geometry;
use crate::hits::{self, Beam, Scene};
use crate::scan::{self, ScanModelC};
use crate::WEAK;

/// What the chain knows of one sweep: its start `t0`, each beam's time after it (`offsets`,
/// `(steps / ARES) * period`), each beam's direction in the body frame (`beams`, 3 a beam),
/// the scanner's height on the body's vertical axis and the history rows around the sweep.
pub struct Sweep<'a> {
    pub rows: &'a [f64],
    pub t0: f64,
    pub offsets: &'a [f64],
    pub beams: &'a [f64],
    pub mount_z: f64,
}

/// `d / np.linalg.norm(d)` for one row of a (N, 3) array: numpy squares the components and
/// sums them in order, `(x x + y y) + z z` (tests/world/test_revolution.py checks it by name),
/// then one square root and one division a component.
fn unit(d: [f64; 3]) -> [f64; 3] {
    let norm = ((d[0] * d[0] + d[1] * d[1]) + d[2] * d[2]).sqrt();
    [d[0] / norm, d[1] / norm, d[2] / norm]
}

/// The beams of `sweep` in the world, unit directions: the geometry of every beam first, then
/// the normalization over all of them (independent of each other, so they overlap).
fn beams(sweep: &Sweep) -> Vec<Beam> {
    let n = sweep.offsets.len();
    let mut track = geometry::Track::new(sweep.rows);
    let mut beams: Vec<Beam> = (0..n)
        .map(|i| {
            let t = sweep.t0 + sweep.offsets[i];
            let b = [
                sweep.beams[3 * i],
                sweep.beams[3 * i + 1],
                sweep.beams[3 * i + 2],
            ];
            let (o, d) = geometry::beam(&mut track, t, b, sweep.mount_z);
            Beam {
                ox: o[0],
                oy: o[1],
                oz: o[2],
                dx: d[0],
                dy: d[1],
                dz: d[2],
            }
        })
        .collect();
    for b in beams.iter_mut() {
        [b.dx, b.dy, b.dz] = unit([b.dx, b.dy, b.dz]);
    }
    beams
}

/// Distances (mm or error codes) and intensities of every beam of `sweep` into `dist` and
/// `inten` (one a beam), `normal` the standard normal draws of their noise.
pub fn revolution(
    scene: &Scene,
    sweep: &Sweep,
    max_range_m: f64,
    model: &ScanModelC,
    normal: &[f64],
    dist: &mut [i64],
    inten: &mut [i64],
) {
    let beams = beams(sweep);
    let n = beams.len();
    let mut range = vec![0.0; n];
    let mut class = vec![0i8; n];
    let mut mat = vec![0i8; n];
    hits::cast(scene, &beams, max_range_m, &mut range, &mut class, &mut mat);
    for i in 0..n {
        (dist[i], inten[i]) = scan::beam(model, range[i], class[i] == WEAK, normal[i]);
    }
}

//! Compiled inner loops of the harness, called from Python through a plain C ABI (ctypes,
//! emulators/compiled.py).
//!
//! `hil_cast_rays` is `harness/raycast.py`'s `_cast`: the same IEEE operations in the same
//! order, one beam and one primitive at a time, so every range and material is bit for bit what
//! the numpy path gives (a test compares both). No transcendental function reaches a result:
//! `atan2` and `asin` only widen the broadphase's azimuth intervals, which decide which pairs are
//! tested, never what a test computes.
//!
//! `hil_scan_codes` is the rest of a revolution (emulators/scip/scan.py): noise, millimetres,
//! error codes, intensities.
//!
//! `hil_beam_geometry` is a scan's beam origins and directions in the world
//! (harness/raycast.py `ScannerView.rays`).
//!
//! `hil_plant_run` is the plant's 250 Hz step with the autopilot's outer loop before it
//! (emulators/pixhawk/ahead.py), as many steps as it may take at once.
//!
//! `hil_specific_force` is what the stub's accelerometer reads (emulators/pixhawk/streams.py).
//!
//! `hil_scan_revolution` is a whole revolution from the vehicle's history to its codes: the
//! beams' geometry, the cast and the codes in one call (`revolution`), for the scanners of a
//! flight while nothing impairs what they see.

mod broad;
mod contact;
mod geometry;
mod hits;
mod imu;
pub mod plant;
pub mod pymath;
mod revolution;
mod scan;

use hits::{Beam, Scene};

/// Return classes (harness/raycast.py).
pub const RETURN: i8 = 0;
pub const WEAK: i8 = 1;
pub const NONE: i8 = 2;

/// The version of this ABI; `harness/kernel.py` refuses a library that answers another.
#[no_mangle]
pub extern "C" fn hil_kernels_abi() -> u32 {
    6
}

/// A world as column arrays (harness/world/model.py `WorldArrays`), borrowed from Python.
#[repr(C)]
pub struct WorldC {
    pub n_walls: usize,
    /// x0, y0, ex, ey, bottom, top: six columns of `n_walls` each, one after the other.
    pub wall_cols: *const f64,
    pub wall_mat: *const i8,
    pub n_boxes: usize,
    pub box_center: *const f64,  // (B, 2)
    pub box_half: *const f64,    // (B, 2)
    pub box_cs: *const f64,      // (B, 2) cos, sin of the yaw
    pub box_z: *const f64,       // (B, 2)
    pub box_corners: *const f64, // (B, 4, 2)
    pub box_mat: *const i8,
    pub n_pillars: usize,
    pub pil_center: *const f64, // (P, 2)
    pub pil_radius: *const f64, // (P,)
    pub pil_z: *const f64,      // (P, 2)
    pub pil_mat: *const i8,
    pub floor_m: f64,
    pub ceiling_m: f64,
    pub floor_mat: i8,
    pub ceiling_mat: i8,
    pub glass: i8,
    pub dark: i8,
    pub dark_max_range_m: f64,
}

/// Cast `n` rays (origins and unit directions, (n, 3) row-major) against `world`; write the
/// range (inf: no return), class and material (-1: none) of each into the three outputs.
///
/// # Safety
/// Every pointer must be valid for the lengths its counts give, and the outputs for `n`.
#[no_mangle]
pub unsafe extern "C" fn hil_cast_rays(
    world: *const WorldC,
    n: usize,
    origins: *const f64,
    dirs: *const f64,
    max_range_m: f64,
    out_range: *mut f64,
    out_class: *mut i8,
    out_mat: *mut i8,
) {
    if n == 0 {
        return;
    }
    let w = &*world;
    let scene = Scene::borrow(w);
    let o = std::slice::from_raw_parts(origins, 3 * n);
    let d = std::slice::from_raw_parts(dirs, 3 * n);
    let beams: Vec<Beam> = (0..n)
        .map(|i| Beam {
            ox: o[3 * i],
            oy: o[3 * i + 1],
            oz: o[3 * i + 2],
            dx: d[3 * i],
            dy: d[3 * i + 1],
            dz: d[3 * i + 2],
        })
        .collect();
    let range = std::slice::from_raw_parts_mut(out_range, n);
    let class = std::slice::from_raw_parts_mut(out_class, n);
    let mat = std::slice::from_raw_parts_mut(out_mat, n);
    hits::cast(&scene, &beams, max_range_m, range, class, mat);
}

/// Distances and intensities of `n` beams (`scan::beam` each) into `out_dist` and `out_inten`.
///
/// # Safety
/// `range_m`, `weak` (0 or 1) and `normal` must be valid for `n` reads, the outputs for `n`.
#[no_mangle]
pub unsafe extern "C" fn hil_scan_codes(
    model: *const scan::ScanModelC,
    n: usize,
    range_m: *const f64,
    weak: *const u8,
    normal: *const f64,
    out_dist: *mut i64,
    out_inten: *mut i64,
) {
    if n == 0 {
        return;
    }
    let m = &*model;
    let r = std::slice::from_raw_parts(range_m, n);
    let w = std::slice::from_raw_parts(weak, n);
    let z = std::slice::from_raw_parts(normal, n);
    let dist = std::slice::from_raw_parts_mut(out_dist, n);
    let inten = std::slice::from_raw_parts_mut(out_inten, n);
    for i in 0..n {
        (dist[i], inten[i]) = scan::beam(m, r[i], w[i] != 0, z[i]);
    }
}

/// Figures per step `hil_plant_run` writes (emulators/pixhawk/ahead.py reads them by name).
pub const PLANT_ROW: usize = 29;

fn plant_row(s: &plant::StateC, c: &plant::Command, row: &mut [f64]) {
    row[0] = s.t;
    row[1..4].copy_from_slice(&s.pos);
    row[4..7].copy_from_slice(&s.vel);
    row[7..10].copy_from_slice(&s.acc);
    row[10..13].copy_from_slice(&[s.roll, s.pitch, s.yaw]);
    row[13..16].copy_from_slice(&s.rates);
    row[16..20].copy_from_slice(&[s.az_actual, s.on_ground, s.landed, s.vz_int]);
    row[20..23].copy_from_slice(&[s.vel_int[0], s.vel_int[1], s.yaw_sp]);
    let az_mode = if c.az_mode { 1.0 } else { 0.0 };
    row[23..29].copy_from_slice(&[c.accel[0], c.accel[1], c.vz, c.az, az_mode, c.yaw]);
}

/// Up to `max_steps` steps of the outer loop and the plant from `state`, while the vehicle is
/// in the air, no failsafe is due before a step, and (with `world`) the step ends clear of
/// everything by a margin; each step's figures into `out_rows` (`PLANT_ROW` each) and `state`
/// moved to the last. Returns the number of steps taken.
///
/// # Safety
/// `plant` and `state` must be valid, `world` valid or null, `out_rows` valid for
/// `max_steps * PLANT_ROW` writes.
#[no_mangle]
pub unsafe extern "C" fn hil_plant_run(
    plant: *const plant::PlantC,
    state: *mut plant::StateC,
    world: *const WorldC,
    radius: f64,
    height: f64,
    max_steps: usize,
    out_rows: *mut f64,
) -> usize {
    let p = &*plant;
    let s = &mut *state;
    let scene = if world.is_null() {
        None
    } else {
        Some(Scene::borrow(&*world))
    };
    let rows = std::slice::from_raw_parts_mut(out_rows, max_steps * PLANT_ROW);
    let mut n = 0;
    while n < max_steps && s.landed == 0.0 && !plant::failsafe_due(p, s.t) {
        let mut next = *s;
        let cmd = plant::control(p, &mut next);
        plant::step(p, &mut next, &cmd);
        if let Some(sc) = &scene {
            if !contact::clear(sc, next.pos, radius, height) {
                break;
            }
        }
        plant_row(&next, &cmd, &mut rows[n * PLANT_ROW..(n + 1) * PLANT_ROW]);
        *s = next;
        n += 1;
    }
    n
}

/// `math.hypot(x, y)` as the plant kernel computes it (`pymath::hypot`), for the tests that
/// compare it with CPython's.
#[no_mangle]
pub extern "C" fn hil_py_hypot(x: f64, y: f64) -> f64 {
    pymath::hypot(x, y)
}

/// Origins and directions ((n, 3) each, row-major) of `n` beams at `times`, each along its
/// body-frame direction in `beams` ((n, 3)), from a scanner at `mount_z` on the body's vertical
/// axis, the pose interpolated from `rows` ((nrows, 7) of the vehicle's history, nrows >= 2).
///
/// # Safety
/// `rows` must be valid for `nrows * 7` reads, `times` for `n`, `beams` and both outputs for
/// `3 * n`.
#[no_mangle]
pub unsafe extern "C" fn hil_beam_geometry(
    rows: *const f64,
    nrows: usize,
    times: *const f64,
    n: usize,
    beams: *const f64,
    mount_z: f64,
    out_origins: *mut f64,
    out_dirs: *mut f64,
) {
    if n == 0 || nrows < 2 {
        return;
    }
    let rows = std::slice::from_raw_parts(rows, nrows * 7);
    let times = std::slice::from_raw_parts(times, n);
    let beams = std::slice::from_raw_parts(beams, 3 * n);
    let origins = std::slice::from_raw_parts_mut(out_origins, 3 * n);
    let dirs = std::slice::from_raw_parts_mut(out_dirs, 3 * n);
    let mut track = geometry::Track::new(rows);
    for i in 0..n {
        let b = [beams[3 * i], beams[3 * i + 1], beams[3 * i + 2]];
        let (o, d) = geometry::beam(&mut track, times[i], b, mount_z);
        origins[3 * i..3 * i + 3].copy_from_slice(&o);
        dirs[3 * i..3 * i + 3].copy_from_slice(&d);
    }
}

/// The specific force (FRD) for the world acceleration `ax`, `ay`, `az` (ENU) at `roll`,
/// `pitch`, `yaw`, into `out` (3 values): `imu::specific_force_frd`.
///
/// # Safety
/// `out` must be valid for 3 writes.
#[no_mangle]
pub unsafe extern "C" fn hil_specific_force(
    ax: f64,
    ay: f64,
    az: f64,
    roll: f64,
    pitch: f64,
    yaw: f64,
    out: *mut f64,
) {
    let f = imu::specific_force_frd([ax, ay, az], roll, pitch, yaw);
    std::slice::from_raw_parts_mut(out, 3).copy_from_slice(&f);
}

/// Distances and intensities of the `n` beams of one revolution into `out_dist` and
/// `out_inten` (`revolution::revolution`): beam `i` at `t0 + offsets[i]` along `beams[i]` (body
/// frame, (n, 3)) from a scanner `mount_z` above the body origin, the pose interpolated from
/// `rows` ((nrows, 7), nrows >= 2), cast against `world` up to `max_range_m`, its noise
/// `normal[i]`.
///
/// # Safety
/// `world`, `model` and every pointer must be valid: `rows` for `nrows * 7` reads, `offsets`
/// and `normal` for `n`, `beams` for `3 * n`, both outputs for `n` writes.
#[no_mangle]
pub unsafe extern "C" fn hil_scan_revolution(
    world: *const WorldC,
    rows: *const f64,
    nrows: usize,
    t0: f64,
    offsets: *const f64,
    beams: *const f64,
    n: usize,
    mount_z: f64,
    max_range_m: f64,
    model: *const scan::ScanModelC,
    normal: *const f64,
    out_dist: *mut i64,
    out_inten: *mut i64,
) {
    if n == 0 || nrows < 2 {
        return;
    }
    let sweep = revolution::Sweep {
        rows: std::slice::from_raw_parts(rows, nrows * 7),
        t0,
        offsets: std::slice::from_raw_parts(offsets, n),
        beams: std::slice::from_raw_parts(beams, 3 * n),
        mount_z,
    };
    revolution::revolution(
        &Scene::borrow(&*world),
        &sweep,
        max_range_m,
        &*model,
        std::slice::from_raw_parts(normal, n),
        std::slice::from_raw_parts_mut(out_dist, n),
        std::slice::from_raw_parts_mut(out_inten, n),
    );
}

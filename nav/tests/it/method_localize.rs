//! The localizer end to end on synthetic scans of an office (docs/METHOD.md section 5 steps 1-8):
//! heading and displacement recovered over a sequence of poses, in the contract's map frame.

use crate::common::{URG_NOISE, UTM_NOISE};
use orthonav::config::{Config, TranslationMode};
use orthonav::localizer::{Attitude, Localizer};
use orthonav::modop::{paper_mod, wrap_pi};
use orthonav::scan::synth::{Pose, World};
use orthonav::scan::ScanGeometry;

const DT: f64 = 0.025;

/// A smooth 8 s path through the office: 5 m along x, a sway in y, yaw swinging +-0.4 rad
/// around the start heading, tilting as if accelerating.
fn pose(t: f64, yaw0: f64) -> Pose {
    let s = 0.5 * (1.0 - (std::f64::consts::PI * t / 8.0).cos());
    Pose {
        x: 2.0 + 5.0 * s,
        y: 2.0 + 0.5 * (0.8 * t).sin(),
        z: 1.0 + 0.2 * (0.5 * t).sin(),
        roll: 0.05 * (1.3 * t).sin(),
        pitch: 0.06 * (0.9 * t).cos(),
        yaw: yaw0 + 0.4 * (0.7 * t).sin(),
    }
}

struct Run {
    max_pos_err: f64,
    final_pos_err: f64,
    max_yaw_err: f64,
    max_z_err: f64,
    heading_ok_all: bool,
}

fn fly(cfg: &Config, yaw0: f64, gyro: bool) -> Run {
    let world = World::office();
    let (gh, gv) = (ScanGeometry::utm30lx(), ScanGeometry::urg04lx());
    let mut loc = Localizer::new(cfg, gh, gv);
    let start = pose(0.0, yaw0);
    // Contract rule: map x along the wall direction nearest the initial heading.
    let alpha = cfg.alpha();
    let map_rot = yaw0 - paper_mod(yaw0, alpha);
    let (ms, mc) = map_rot.sin_cos();
    let to_map = |p: &Pose| {
        let (dx, dy) = (p.x - start.x, p.y - start.y);
        (
            mc * dx + ms * dy,
            -ms * dx + mc * dy,
            wrap_pi(p.yaw - map_rot),
        )
    };
    let mut run = Run {
        max_pos_err: 0.0,
        final_pos_err: 0.0,
        max_yaw_err: 0.0,
        max_z_err: 0.0,
        heading_ok_all: true,
    };
    let n = (8.0 / DT) as usize;
    for k in 0..=n {
        let t = k as f64 * DT;
        let p = pose(t, yaw0);
        let yaw_rate_flu = 0.4 * 0.7 * (0.7 * t).cos();
        // MAVLink attitude: roll as is, pitch and yaw rate with flipped signs (FRD vs FLU).
        let att = Attitude {
            roll: p.roll,
            pitch: -p.pitch,
            yaw_rate: gyro.then_some(-yaw_rate_flu),
        };
        if k % 4 == 0 {
            // Each scanner's own clock; beams cast at their acquisition times across the sweep.
            let at = |ts: f64| pose(ts - 100.0, yaw0);
            let v = world.swept_scan(
                &gv,
                &cfg.vertical_mount,
                &at,
                100.0 + t,
                URG_NOISE,
                k as u64 + 99,
            );
            loc.process_vertical(&v, att);
        }
        let at = |ts: f64| pose(ts - 5.0, yaw0);
        let h = world.swept_scan(
            &gh,
            &cfg.horizontal_mount,
            &at,
            5.0 + t,
            UTM_NOISE,
            k as u64,
        );
        let e = loc.process_horizontal(&h, att);
        let (x, y, yaw) = to_map(&p);
        let pe = (e.x - x).hypot(e.y - y);
        run.max_pos_err = run.max_pos_err.max(pe);
        run.final_pos_err = pe;
        run.max_yaw_err = run.max_yaw_err.max(wrap_pi(e.yaw - yaw).abs());
        if k >= 4 {
            run.max_z_err = run.max_z_err.max((e.z - p.z).abs());
            if (e.z - p.z).abs() > 0.03 {
                eprintln!("k {k} z {} true {} ok {}", e.z, p.z, e.height_ok);
            }
        }
        run.heading_ok_all &= e.heading_ok && e.height_ok;
    }
    eprintln!(
        "mode {:?} keyframes {} gyro {gyro}: max pos {:.4} final {:.4} yaw {:.3} deg z {:.4}",
        cfg.translation_mode,
        cfg.keyframes,
        run.max_pos_err,
        run.final_pos_err,
        run.max_yaw_err.to_degrees(),
        run.max_z_err
    );
    run
}

#[test]
fn keyframes_track_the_office_path() {
    let r = fly(&Config::default(), 1.7, true);
    assert!(r.heading_ok_all);
    assert!(
        r.max_yaw_err < 0.3f64.to_radians(),
        "yaw error {} deg",
        r.max_yaw_err.to_degrees()
    );
    assert!(r.max_pos_err < 0.06, "max position error {}", r.max_pos_err);
    assert!(
        r.final_pos_err < 0.05,
        "final position error {}",
        r.final_pos_err
    );
    // z comes from the last vertical scan, up to 0.1 s old at 0.1 m/s of climb
    assert!(r.max_z_err < 0.03, "z error {}", r.max_z_err);
}

#[test]
fn every_mode_tracks() {
    for mode in [
        TranslationMode::Points,
        TranslationMode::Lines,
        TranslationMode::Both,
    ] {
        for keyframes in [true, false] {
            let cfg = Config {
                translation_mode: mode,
                keyframes,
                ..Config::default()
            };
            let r = fly(&cfg, 0.2, false);
            assert!(
                r.max_yaw_err < 0.3f64.to_radians(),
                "{mode:?} kf={keyframes}: yaw {}",
                r.max_yaw_err
            );
            // Points frame to frame (the paper's figure 4 mode) adds up per-frame errors of
            // corners and end points at 30 mm range noise; everything else stays within 5 cm.
            let bound = if mode == TranslationMode::Points && !keyframes {
                0.12
            } else {
                0.05
            };
            assert!(
                r.max_pos_err < bound,
                "{mode:?} kf={keyframes}: position error {}",
                r.max_pos_err
            );
        }
    }
}

#[test]
fn map_frame_follows_the_nearest_wall_direction() {
    // Starting 60 degrees from a wall, map x is the wall 30 degrees to the left.
    let cfg = Config::default();
    let mut loc = Localizer::new(&cfg, ScanGeometry::utm30lx(), ScanGeometry::urg04lx());
    let p = Pose {
        x: 4.0,
        y: 2.5,
        z: 1.0,
        yaw: 60f64.to_radians(),
        ..Pose::default()
    };
    let scan = World::office().scan(
        &ScanGeometry::utm30lx(),
        &cfg.horizontal_mount,
        &p,
        0.0,
        UTM_NOISE,
        1,
    );
    let e = loc.process_horizontal(&scan, Attitude::default());
    assert!(
        (e.yaw + 30f64.to_radians()).abs() < 0.2f64.to_radians(),
        "yaw {}",
        e.yaw.to_degrees()
    );
    assert_eq!((e.x, e.y), (0.0, 0.0));
    assert!(!e.height_ok, "no vertical scan yet");
}

#[test]
fn empty_scans_coast_and_flag() {
    let cfg = Config::default();
    let g = ScanGeometry::utm30lx();
    let mut loc = Localizer::new(&cfg, g, ScanGeometry::urg04lx());
    let scan = World::office().scan(
        &g,
        &cfg.horizontal_mount,
        &Pose {
            x: 4.0,
            y: 2.5,
            ..Pose::default()
        },
        0.0,
        0.0,
        1,
    );
    assert!(
        loc.process_horizontal(&scan, Attitude::default())
            .heading_ok
    );
    let blind = orthonav::scan::Scan {
        timestamp_s: 0.025,
        first_step: 0,
        cluster: 1,
        ranges_mm: vec![1; 1081],
    };
    let e = loc.process_horizontal(&blind, Attitude::default());
    assert!(!e.heading_ok && e.lines_used == 0);
    assert!(e.x.abs() < 1e-9 && e.yaw.abs() < 1e-3);
    // The blind frame did not replace the reference: the walls match again afterwards.
    let again = orthonav::scan::Scan {
        timestamp_s: 0.04,
        ..scan.clone()
    };
    let e = loc.process_horizontal(&again, Attitude::default());
    assert!(
        e.heading_ok && e.lines_matched >= 4 && e.points_matched >= 4,
        "{e:?}"
    );
    assert!(e.x.hypot(e.y) < 1e-3, "{e:?}");
    // malformed input: fewer values than the geometry, a bogus cluster count: no panic
    let odd = orthonav::scan::Scan {
        timestamp_s: 0.05,
        first_step: 1000,
        cluster: 0,
        ranges_mm: vec![5000; 500],
    };
    let _ = loc.process_horizontal(
        &odd,
        Attitude {
            roll: f64::NAN,
            pitch: 0.0,
            yaw_rate: Some(f64::INFINITY),
        },
    );
    let e = loc.estimate();
    assert!(e.t == 0.05);
}

/// An octagonal hall (edges at multiples of 45 degrees) around a diamond kiosk, as the hall45
/// scenario: alpha = 45.
fn octagon_hall() -> World {
    let mut w = World {
        ceiling_m: 3.0,
        ..World::default()
    };
    let ring = |r: f64, n: usize, phase: f64| -> Vec<[f64; 2]> {
        (0..n)
            .map(|k| {
                let a = phase + std::f64::consts::TAU * k as f64 / n as f64;
                [8.0 + r * a.cos(), 8.0 + r * a.sin()]
            })
            .collect()
    };
    for poly in [ring(7.0, 8, 22.5f64.to_radians()), ring(0.8, 4, 0.0)] {
        for k in 0..poly.len() {
            w.walls.push([poly[k], poly[(k + 1) % poly.len()]]);
        }
    }
    w
}

#[test]
fn alpha_45_hall_tracks_a_diagonal_leg() {
    let cfg = Config {
        alpha_deg: 45.0,
        ..Config::default()
    };
    let (gh, gv) = (ScanGeometry::utm30lx(), ScanGeometry::urg04lx());
    let world = octagon_hall();
    let mut loc = Localizer::new(&cfg, gh, gv);
    // From (4.5, 8) towards (8, 4.5) at 0.5 m/s, heading 10 degrees, turning slowly.
    let pose = |t: f64| Pose {
        x: 4.5 + 0.35 * t,
        y: 8.0 - 0.35 * t,
        z: 1.0,
        yaw: 0.17 + 0.05 * t,
        ..Pose::default()
    };
    // Map x: the 45-degree grid direction nearest 10 degrees is 0: map = world shifted.
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..320 {
        let t = k as f64 * 0.025;
        let at = |ts: f64| pose(ts);
        let scan = world.swept_scan(&gh, &cfg.horizontal_mount, &at, t, UTM_NOISE, k);
        let att = Attitude {
            yaw_rate: Some(-0.05),
            ..Attitude::default()
        };
        let e = loc.process_horizontal(&scan, att);
        let p = pose(t);
        worst.0 = worst.0.max(wrap_pi(e.yaw - p.yaw).abs());
        worst.1 = worst.1.max((e.x - (p.x - 4.5)).hypot(e.y - (p.y - 8.0)));
    }
    eprintln!(
        "alpha 45 hall: yaw {:.3} deg, position {:.4} m",
        worst.0.to_degrees(),
        worst.1
    );
    assert!(worst.0 < 0.5f64.to_radians() && worst.1 < 0.05, "{worst:?}");
}

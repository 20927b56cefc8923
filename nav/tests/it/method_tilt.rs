//! What the tilted airframe does to the method, on synthetic scans: the horizontal scan plane
//! meets the floor, the ceiling and table tops in straight lines that move with the tilt, the
//! far end wall of a corridor drops out of view while the vehicle accelerates, and a row of
//! tables hides the floor from the vertical scanner.

use crate::common::{G, URG_NOISE, UTM_NOISE};
use orthonav::config::{Config, HeadingWeight};
use orthonav::heading::HeadingTracker;
use orthonav::height::HeightEstimator;
use orthonav::lines::Line;
use orthonav::localizer::{Attitude, Localizer};
use orthonav::scan::synth::{Pose, Table, World};
use orthonav::scan::ScanGeometry;
use std::f64::consts::FRAC_PI_2;

/// A 30 m x 2.4 m corridor, 2.6 m high.
fn corridor() -> World {
    let mut w = World {
        ceiling_m: 2.6,
        ..World::default()
    };
    w.add_box([0.0, 0.0], [30.0, 2.4]);
    w
}

/// Accelerate at `a` for 1.5 s, cruise 2 s, brake at `a` for 1.5 s, hover 1 s; starting at
/// x = 2 m. Returns (x, v, acceleration).
fn along(t: f64, a: f64) -> (f64, f64, f64) {
    let (t1, t2, t3) = (1.5, 3.5, 5.0);
    let v1 = a * t1;
    let x1 = 0.5 * a * t1 * t1;
    let x2 = x1 + v1 * (t2 - t1);
    if t < t1 {
        (2.0 + 0.5 * a * t * t, a * t, a)
    } else if t < t2 {
        (2.0 + x1 + v1 * (t - t1), v1, 0.0)
    } else if t < t3 {
        let s = t - t2;
        (2.0 + x2 + v1 * s - 0.5 * a * s * s, v1 - a * s, -a)
    } else {
        (2.0 + x2 + 0.5 * v1 * (t3 - t2), 0.0, 0.0)
    }
}

/// Fly the corridor at 10 Hz with the tilt a multirotor needs for the acceleration (no drag);
/// returns the largest along-axis error.
fn fly_corridor(cfg: &Config) -> f64 {
    let world = corridor();
    let (gh, gv) = (ScanGeometry::utm30lx(), ScanGeometry::urg04lx());
    let mut loc = Localizer::new(cfg, gh, gv);
    let a = 0.6; // 3.5 degrees of pitch: the end wall at 26 m drops below the floor
    let pose = |t: f64| {
        let (x, _, acc) = if t < 0.0 {
            (2.0, 0.0, 0.0)
        } else {
            along(t, a)
        };
        Pose {
            x,
            y: 1.2,
            z: 1.0,
            // FLU pitch: positive lowers the nose, which accelerates forward
            pitch: (acc / G).atan(),
            ..Pose::default()
        }
    };
    let dt = 0.1;
    let mut worst: f64 = 0.0;
    // hover first: the height and the ceiling are known before the flight starts
    for k in 0..70 {
        let t = k as f64 * dt - 1.0;
        let p = pose(t);
        let att = Attitude {
            roll: p.roll,
            pitch: -p.pitch,
            yaw_rate: Some(0.0),
        };
        let v = world.scan(&gv, &cfg.vertical_mount, &p, 100.0 + t, URG_NOISE, k + 500);
        loc.process_vertical(&v, att);
        let h = world.scan(&gh, &cfg.horizontal_mount, &p, 10.0 + t, UTM_NOISE, k);
        let e = loc.process_horizontal(&h, att);
        if t >= 0.0 {
            let err = (e.x - (p.x - 2.0)).abs();
            if std::env::var_os("TILT_DEBUG").is_some() {
                eprintln!(
                    "t {t:.1} x {:.3} est {:.3} vx {:.3} lines {} pts {}",
                    p.x - 2.0,
                    e.x,
                    e.vx,
                    e.lines_matched,
                    e.points_matched
                );
            }
            worst = worst.max(err);
        }
        assert!((e.y).abs() < 0.05, "t {t}: y {}", e.y);
    }
    worst
}

#[test]
fn corridor_axis_follows_the_tilt_while_the_end_wall_is_out_of_view() {
    let cfg = Config {
        drag_per_s: 0.0,
        ..Config::default()
    };
    let with = fly_corridor(&cfg);
    let without = fly_corridor(&Config {
        tilt_acceleration: false,
        ..cfg.clone()
    });
    eprintln!("along-axis error: with tilt acceleration {with:.3} m, without {without:.3} m");
    assert!(with < 0.12, "with tilt acceleration: {with}");
    assert!(
        without > 4.0 * with,
        "the test must show the problem: {without}"
    );
}

#[test]
fn ceiling_seen_by_the_vertical_scanner() {
    let cfg = Config::default();
    let g = ScanGeometry::urg04lx();
    let mut h = HeightEstimator::new(&cfg, g);
    let w = corridor();
    let p = Pose {
        x: 10.0,
        y: 1.2,
        z: 1.0,
        ..Pose::default()
    };
    let r = h.process(
        &w.scan(&g, &cfg.vertical_mount, &p, 0.0, URG_NOISE, 1),
        0.0,
        0.0,
    );
    assert!(r.ok && (r.height - 1.0).abs() < 0.02, "{r:?}");
    let c = r.ceiling.expect("ceiling in view");
    assert!((c - 1.6).abs() < 0.03, "ceiling {c}");
}

/// A row of tables with 0.05 m gaps: over the middle of one, the floor shows only through the
/// gaps and beyond the row's ends, too short or too far for a floor line.
#[test]
fn height_holds_over_a_row_of_tables() {
    let cfg = Config::default();
    let g = ScanGeometry::urg04lx();
    let mut w = World {
        ceiling_m: 3.0,
        ..World::default()
    };
    w.add_box([0.0, 0.0], [10.0, 6.0]);
    for x0 in [2.2, 3.85, 5.5] {
        w.tables.push(Table {
            min: [x0, 2.6],
            max: [x0 + 1.6, 3.4],
            height_m: 0.76,
        });
    }
    let mut h = HeightEstimator::new(&cfg, g);
    let mut worst: f64 = 0.0;
    let mut surface = 0;
    for k in 0..=70 {
        let x = 1.0 + 0.1 * k as f64;
        let z = 0.95;
        let p = Pose {
            x,
            y: 3.0,
            z,
            ..Pose::default()
        };
        let scan = w.scan(&g, &cfg.vertical_mount, &p, 0.1 * k as f64, URG_NOISE, k);
        let r = h.process(&scan, 0.0, 0.0);
        assert!(r.ok, "x {x}: no height {r:?}");
        worst = worst.max((r.height - z).abs());
        surface += r.from_surface as usize;
    }
    assert!(worst < 0.03, "height error {worst}");
    assert!(
        surface > 0,
        "the floor was always in view: the test shows nothing"
    );
}

/// Walls at the grid plus one long straight line 12 degrees off (the tilted plane meeting the
/// ceiling through a window): with the gyro prediction the walls keep the heading.
#[test]
fn a_long_line_off_the_prediction_does_not_pull_the_heading() {
    let alpha = FRAC_PI_2;
    let line = |dir: f64, length: f64, n: usize| Line {
        a: dir + FRAC_PI_2,
        length,
        start: 0,
        end: n,
        ..Line::default()
    };
    let walls = || {
        vec![
            line(0.0, 10.0, 300),
            line(FRAC_PI_2, 3.0, 110),
            line(0.0, 5.0, 120),
        ]
    };
    let mut t =
        HeadingTracker::with_weighting(alpha, 4f64.to_radians(), 0.4, HeadingWeight::Information);
    t.update(&mut walls(), 0.0);
    let mut lines = walls();
    lines.push(line(12f64.to_radians(), 20.0, 170));
    let mut plain = t.clone();
    let u = plain.update(&mut lines.clone(), 0.0);
    assert!(
        u.psi.abs() > 5f64.to_radians(),
        "ungated the long line wins: {u:?}"
    );
    let u = t.update_within(&mut lines, 0.0, 6f64.to_radians());
    assert!(u.ok && u.psi.abs() < 0.2f64.to_radians(), "{u:?}");
    assert_eq!(u.lines_used, 3);
    assert!(!lines[3].on_grid);
}

/// A gyro that reads nothing while the vehicle turns must not freeze the heading: the walls,
/// all outside the gate, still win.
#[test]
fn a_silent_gyro_does_not_freeze_the_heading() {
    let alpha = FRAC_PI_2;
    let walls = |psi: f64| -> Vec<Line> {
        (0..4)
            .map(|k| Line {
                a: k as f64 * alpha - psi + FRAC_PI_2,
                length: 3.0,
                start: 0,
                end: 100,
                ..Line::default()
            })
            .collect()
    };
    let mut t = HeadingTracker::new(alpha, 4f64.to_radians(), 0.4);
    t.update(&mut walls(0.0), 0.0);
    let turn = 10f64.to_radians();
    let u = t.update_within(&mut walls(turn), 0.0, 6f64.to_radians());
    assert!(u.ok && (u.psi - turn).abs() < 1e-3, "{u:?}");
}

//! Scanner gaps at cruise speed in a corridor whose door niches repeat along it: the pose is
//! dead-reckoned through the gap on the attitude stream and re-acquired around that
//! prediction, never at the pose where the scans stopped nor on a jamb one niche away.

use crate::common::{G, URG_NOISE, UTM_NOISE};
use orthonav::config::Config;
use orthonav::localizer::{Attitude, Localizer};
use orthonav::scan::synth::{Pose, World};
use orthonav::scan::ScanGeometry;

/// The fixture's corridor: 30 m x 2.4 m, door niches 0.9 m wide and 0.15 m deep (their jambs
/// are the only features along the axis besides the end walls).
fn corridor() -> World {
    let mut w = World {
        ceiling_m: 2.6,
        ..World::default()
    };
    let (south, north) = ([6.0, 15.0, 24.0], [9.6, 18.6]);
    let mut wall = |y: f64, depth: f64, doors: &[f64]| {
        let mut x = 0.0;
        for &d in doors {
            w.walls.push([[x, y], [d, y]]);
            w.walls.push([[d, y], [d, y + depth]]);
            w.walls.push([[d, y + depth], [d + 0.9, y + depth]]);
            w.walls.push([[d + 0.9, y + depth], [d + 0.9, y]]);
            x = d + 0.9;
        }
        w.walls.push([[x, y], [30.0, y]]);
    };
    wall(0.0, -0.15, &south);
    wall(2.4, 0.15, &north);
    w.walls.push([[0.0, 0.0], [0.0, 2.4]]);
    w.walls.push([[30.0, 0.0], [30.0, 2.4]]);
    w
}

/// Hover at x = 3 until t = 0, accelerate at 0.5 m/s^2 to 1 m/s, cruise: (x, acceleration).
fn along(t: f64) -> (f64, f64) {
    if t < 0.0 {
        (3.0, 0.0)
    } else if t < 2.0 {
        (3.0 + 0.25 * t * t, 0.5)
    } else {
        (4.0 + (t - 2.0), 0.0)
    }
}

fn pose(t: f64) -> Pose {
    let (x, acc) = along(t);
    Pose {
        x,
        y: 1.2,
        z: 1.0,
        // FLU pitch: positive lowers the nose, which accelerates forward
        pitch: (acc / G).atan(),
        ..Pose::default()
    }
}

fn attitude(p: &Pose) -> Attitude {
    Attitude {
        roll: p.roll,
        pitch: -p.pitch,
        yaw_rate: Some(0.0),
    }
}

/// Fly at `period` s per scan with the scans of [gap_at, gap_at + gap) lost (attitude still
/// streaming at 100 Hz when `samples`); returns the largest along-axis error before the gap,
/// on the first frame after it and over the frames after it.
fn fly(cfg: &Config, period: f64, gap_at: f64, gap: f64, samples: bool) -> (f64, f64, f64) {
    fly_jump(cfg, period, gap_at, gap, samples, 0.0)
}

/// As `fly`, the scanner's clock jumping ahead by `jump` s at `gap_at` (no time passes).
fn fly_jump(
    cfg: &Config,
    period: f64,
    gap_at: f64,
    gap: f64,
    samples: bool,
    jump: f64,
) -> (f64, f64, f64) {
    let world = corridor();
    let (gh, gv) = (ScanGeometry::utm30lx(), ScanGeometry::urg04lx());
    let mut loc = Localizer::new(cfg, gh, gv);
    let (mut before, mut first, mut after): (f64, Option<f64>, f64) = (0.0, None, 0.0);
    let mut last_frame: f64 = -2.0;
    let frames = ((gap_at + gap + 4.0 + 2.0) / period) as u64;
    for k in 0..frames {
        let t = k as f64 * period - 2.0;
        if t >= gap_at && t < gap_at + gap {
            continue;
        }
        if samples {
            let mut s = (last_frame * 100.0).floor() / 100.0 + 0.01;
            while s < t {
                loc.propagate(10.0 + s, attitude(&pose(s)));
                s += 0.01;
            }
        }
        last_frame = t;
        let p = pose(t);
        let att = attitude(&p);
        let v = world.scan(&gv, &cfg.vertical_mount, &p, 100.0 + t, URG_NOISE, k + 500);
        loc.process_vertical(&v, att);
        let stamp = 10.0 + t + if t >= gap_at { jump } else { 0.0 };
        let h = world.scan(&gh, &cfg.horizontal_mount, &p, stamp, UTM_NOISE, k);
        let e = loc.process_horizontal(&h, att);
        let err = (e.x - (p.x - 3.0)).abs();
        if t < gap_at {
            before = before.max(err);
        } else if first.is_none() {
            first = Some(err);
        } else {
            after = after.max(err);
        }
    }
    (before, first.unwrap_or(f64::NAN), after)
}

fn cfg() -> Config {
    Config {
        drag_per_s: 0.0, // the synthetic vehicle has none
        ..Config::default()
    }
}

#[test]
fn a_two_second_gap_at_cruise_is_dead_reckoned_and_reacquired() {
    for (period, samples) in [(0.1, true), (0.025, true)] {
        let (before, first, after) = fly(&cfg(), period, 4.5, 2.0, samples);
        eprintln!(
            "{:.0} Hz, attitude samples {samples}: error before {before:.3} m, first frame \
             after the gap {first:.3} m, after {after:.3} m",
            1.0 / period
        );
        assert!(before < 0.12, "before the gap: {before}");
        assert!(first < 0.2, "first frame after the gap: {first}");
        // a jamb one niche away would be 0.9 m off
        assert!(after < 0.2, "after the gap: {after}");
    }
}

#[test]
fn without_dead_reckoning_the_gap_resumes_from_where_the_scans_stopped() {
    let old = Config {
        dead_reckon: false,
        ..cfg()
    };
    let (_, first, after) = fly(&old, 0.1, 4.5, 2.0, true);
    eprintln!("without dead reckoning: first frame {first:.3} m, after {after:.3} m");
    assert!(first.max(after) > 0.6, "the test must show the problem");
}

#[test]
fn a_scanner_clock_jump_is_not_dead_reckoned() {
    // The attitude stream says no time passed: the 3 s the scan clock jumped are not flown.
    let (_, first, after) = fly_jump(&cfg(), 0.025, 4.5, 0.0, true, 3.0);
    eprintln!("clock jump: first frame {first:.3} m, after {after:.3} m");
    assert!(first.max(after) < 0.2, "{first} {after}");
}

#[test]
fn short_gaps_and_no_gap_are_unchanged() {
    // A gap within the scanner-loss timeout extrapolates as before; no gap never touches the
    // dead-reckoned state even with attitude samples streaming.
    for gap in [0.0, 0.3] {
        let with = fly(&cfg(), 0.1, 4.5, gap, true);
        let off = fly(
            &Config {
                dead_reckon: false,
                ..cfg()
            },
            0.1,
            4.5,
            gap,
            true,
        );
        assert_eq!(with, off, "gap {gap}");
    }
}

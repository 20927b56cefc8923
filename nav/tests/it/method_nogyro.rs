//! No gyro (docs/METHOD.md section 5 step 4): a 180-degree, 361-beam scanner at 4 Hz (a SICK LMS as
//! in public office logs), turns of up to 20 degrees between scans, the autopilot reporting no
//! yaw rate at all (`yaw_rate: None`). The paper's limit is alpha/2 = 45 degrees per scan, so
//! the heading must hold without an alias and the position stay bounded; and a room whose desks
//! stand 16 degrees off the walls, longer than the wall pieces in view, must not turn the map.

use orthonav::config::{Config, HeadingWeight};
use orthonav::localizer::{Attitude, Localizer};
use orthonav::modop::wrap_pi;
use orthonav::scan::synth::{Pose, World};
use orthonav::scan::ScanGeometry;
use std::f64::consts::PI;

/// 361 beams over 180 degrees (0.5 degree steps), front at step 180, 4 Hz revolutions.
fn sick_lms() -> ScanGeometry {
    ScanGeometry {
        dmin_mm: 20,
        dmax_mm: 30000,
        ares: 720,
        amin: 0,
        amax: 360,
        afrt: 180,
        scan_period_s: 0.25,
    }
}

/// The paper's step 4 without a gyro: each frame's strongest consensus, no prediction.
fn papers() -> Config {
    Config {
        turn_from_scans: false,
        heading_belief: false,
        ..Config::default()
    }
}

/// Worst heading error (degrees) and ATE RMSE (metres) of an estimate-only flight along `pose`.
fn fly(cfg: &Config, world: &World, pose: &dyn Fn(f64) -> Pose, scans: usize) -> (f64, f64) {
    let (worst, ate, _) = fly_steps(cfg, world, pose, scans);
    (worst, ate)
}

/// As `fly`, with the mean change of the heading error from one frame to the next (degrees):
/// how much the motion between frames is turned wrong.
fn fly_steps(
    cfg: &Config,
    world: &World,
    pose: &dyn Fn(f64) -> Pose,
    scans: usize,
) -> (f64, f64, f64) {
    let g = sick_lms();
    let dt = 0.25;
    let mut loc = Localizer::new(cfg, g, ScanGeometry::urg04lx());
    let p0 = pose(0.0);
    let (mut worst, mut sq, mut n) = (0.0f64, 0.0, 0);
    let (mut last, mut steps) = (None, Vec::new());
    let mut yaw_map0 = None;
    for k in 0..scans {
        let t = k as f64 * dt;
        let scan = world.swept_scan(&g, &cfg.horizontal_mount, pose, t, 0.01, k as u64 + 7);
        let att = Attitude {
            roll: 0.0,
            pitch: 0.0,
            yaw_rate: None,
        };
        let e = loc.process_horizontal(&scan, att);
        let p = pose(t);
        let y0 = *yaw_map0.get_or_insert(e.yaw - p0.yaw);
        let herr = wrap_pi(e.yaw - y0 - p.yaw).to_degrees();
        worst = worst.max(herr.abs());
        if let Some(l) = last.replace(herr) {
            steps.push((herr - l).abs());
        }
        // Origin-aligned position error: the map frame is the start rotated by y0.
        let (s, c) = y0.sin_cos();
        let (dx, dy) = (p.x - p0.x, p.y - p0.y);
        let (mx, my) = (c * dx - s * dy, s * dx + c * dy);
        sq += (e.x - mx).powi(2) + (e.y - my).powi(2);
        n += 1;
    }
    let step = steps.iter().sum::<f64>() / steps.len().max(1) as f64;
    (worst, (sq / n as f64).sqrt(), step)
}

/// A slow loop through the office whose yaw rate swings up to 80 deg/s (20 degrees per scan).
fn swinging_loop(t: f64) -> Pose {
    let peak = 80f64.to_radians(); // rad/s: 20 degrees per scan
    let w = 2.0 * PI / 8.0; // a full swing every 8 s: bounded yaw acceleration
    Pose {
        x: 5.0 + 2.5 * (0.15 * t).cos(),
        y: 3.0 + 1.5 * (0.15 * t).sin(),
        z: 1.0,
        yaw: 0.3 + peak / w * (w * t).sin(),
        ..Pose::default()
    }
}

#[test]
fn four_hz_twenty_degree_turns_without_gyro_hold_heading() {
    let office = World::office();
    let (h_paper, a_paper) = fly(&papers(), &office, &swinging_loop, 240);
    eprintln!("paper's way: heading max {h_paper:.2} deg, ATE {a_paper:.3} m");
    let (h, a) = fly(&Config::default(), &office, &swinging_loop, 240);
    eprintln!("default (turn from the scans, belief): heading max {h:.2} deg, ATE {a:.3} m");
    // The synthetic sweep takes its declared quarter second: de-skew with the turn's rate.
    let deskewed = Config {
        deskew_from_motion: true,
        heading_weight_without_gyro: HeadingWeight::Fit,
        ..Config::default()
    };
    let (h_d, a_d) = fly(&deskewed, &office, &swinging_loop, 240);
    eprintln!("default, de-skewed with the turn: heading max {h_d:.2} deg, ATE {a_d:.3} m");
    assert!(h_paper < 45.0, "alias without prediction: {h_paper} deg");
    // No alias, the sweep's bend (up to 20 degrees within a scan) left in.
    assert!(h < 20.0 && a < 1.5 * a_paper, "default: {h} deg, {a} m");
    assert!(h_d < 10.0, "heading error {h_d} deg: an alias");
    assert!(a_d < 0.4, "ATE {a_d} m");
}

/// An 8 m x 6 m room with four 2.4 m desks set 16 degrees off its walls: more lines off the
/// grid than on it in every scan (a vote that counts lines, not their length, turns the map by
/// 16 degrees here).
fn room_with_skewed_desks() -> World {
    let mut w = World {
        ceiling_m: 2.8,
        ..World::default()
    };
    w.add_box([0.0, 0.0], [8.0, 6.0]);
    let skew = 16f64.to_radians();
    let (c, s) = (2.4 * skew.cos(), 2.4 * skew.sin());
    for (x, y) in [(1.0, 0.8), (4.5, 0.8), (1.0, 4.2), (4.5, 4.2)] {
        w.walls.push([[x, y], [x + c, y + s]]);
    }
    w
}

/// Up the room's middle at 0.3 m/s, turning slowly back and forth.
fn creeping_turns(t: f64) -> Pose {
    Pose {
        x: 1.5 + 0.3 * t,
        y: 3.0,
        z: 1.0,
        yaw: 0.2 * (0.5 * t).sin(),
        ..Pose::default()
    }
}

#[test]
fn skewed_desks_do_not_turn_the_map() {
    let room = room_with_skewed_desks();
    let (h_paper, a_paper) = fly(&papers(), &room, &creeping_turns, 60);
    let (h, a) = fly(&Config::default(), &room, &creeping_turns, 60);
    eprintln!("skewed desks: paper's way heading max {h_paper:.2} deg, ATE {a_paper:.3} m; default {h:.2} deg, {a:.3} m");
    assert!(h < 3.0, "default: heading off by {h} deg");
    assert!(
        a <= a_paper + 0.02,
        "default ATE {a} m, paper's {a_paper} m"
    );
}

#[test]
fn the_keyframe_alignment_steadies_the_heading_among_skewed_desks() {
    let room = room_with_skewed_desks();
    let off = Config {
        keyframe_turn: false,
        ..Config::default()
    };
    let (h_off, a_off, s_off) = fly_steps(&off, &room, &creeping_turns, 60);
    let (h, a, s) = fly_steps(&Config::default(), &room, &creeping_turns, 60);
    eprintln!(
        "skewed desks, heading max / ATE / mean step of the heading error: without the keyframe \
         alignment {h_off:.2} deg, {a_off:.3} m, {s_off:.3} deg; with it {h:.2} deg, {a:.3} m, {s:.3} deg"
    );
    // 0.041 against 0.058 deg when written.
    assert!(
        s < 0.85 * s_off,
        "steps {s} deg with it, {s_off} deg without"
    );
    assert!(h < 3.0 && a <= a_off + 0.005, "{h} deg, {a} m");
}

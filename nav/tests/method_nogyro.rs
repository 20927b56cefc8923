//! No gyro (docs/METHOD.md section 5 step 4): a 180-degree, 361-beam scanner at 4 Hz (a SICK LMS as
//! in public office logs), turns of up to 20 degrees between scans, the autopilot reporting no
//! yaw rate at all (`yaw_rate: None`). The paper's limit is alpha/2 = 45 degrees per scan, so
//! the heading must hold without an alias and the position stay bounded.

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

/// Worst heading error (degrees) and ATE RMSE (metres) of an estimate-only flight through the
/// office: a slow loop whose yaw rate swings up to 80 deg/s (20 degrees per scan).
fn fly(cfg: &Config) -> (f64, f64) {
    let g = sick_lms();
    let world = World::office();
    let dt = 0.25;
    let peak = 80f64.to_radians(); // rad/s: 20 degrees per scan
                                   // Yaw: a sinusoidal rate (physical: bounded acceleration), a full swing every 8 s.
    let pose = |t: f64| Pose {
        x: 5.0 + 2.5 * (0.15 * t).cos(),
        y: 3.0 + 1.5 * (0.15 * t).sin(),
        z: 1.0,
        yaw: 0.3 + peak / (2.0 * PI / 8.0) * (2.0 * PI / 8.0 * t).sin(),
        ..Pose::default()
    };
    let mut loc = Localizer::new(cfg, g, ScanGeometry::urg04lx());
    let p0 = pose(0.0);
    let (mut worst, mut sq, mut n) = (0.0f64, 0.0, 0);
    let mut yaw_map0 = None;
    for k in 0..240 {
        let t = k as f64 * dt;
        let scan = world.swept_scan(&g, &cfg.horizontal_mount, &pose, t, 0.01, k as u64 + 7);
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
        // Origin-aligned position error: the map frame is the start rotated by y0.
        let (s, c) = y0.sin_cos();
        let (dx, dy) = (p.x - p0.x, p.y - p0.y);
        let (mx, my) = (c * dx - s * dy, s * dx + c * dy);
        sq += (e.x - mx).powi(2) + (e.y - my).powi(2);
        n += 1;
    }
    (worst, (sq / n as f64).sqrt())
}

#[test]
fn four_hz_twenty_degree_turns_without_gyro_hold_heading() {
    // The synthetic sweep takes its declared quarter second: de-skew with the motion's rate.
    let cfg = Config {
        motion_prediction: true,
        deskew_from_motion: true,
        heading_weight_without_gyro: HeadingWeight::Fit,
        ..Config::default()
    };
    let (heading, ate) = fly(&cfg);
    // The paper's way (no prediction, no de-skew): no alias either, the sweep's bend remains.
    let (h_paper, a_paper) = fly(&Config::default());
    eprintln!("paper's way: heading max {h_paper:.2} deg, ATE {a_paper:.3} m");
    assert!(h_paper < 45.0, "alias without prediction: {h_paper} deg");
    eprintln!("no gyro, 4 Hz, 20 deg/scan: heading max {heading:.2} deg, ATE {ate:.3} m");
    assert!(heading < 10.0, "heading error {heading} deg: an alias");
    assert!(ate < 0.4, "ATE {ate} m");
}

//! Longer synthetic sequences (docs/METHOD.md section 5 steps 4 and 7): keyframes against drift,
//! a corridor's unobserved axis, the alpha/2 rotation limit and the gyro prediction.

use crate::common::{URG_NOISE, UTM_NOISE};
use orthonav::config::Config;
use orthonav::localizer::{Attitude, Estimate, Localizer};
use orthonav::modop::wrap_pi;
use orthonav::scan::synth::{Pose, World};
use orthonav::scan::ScanGeometry;

fn run(
    cfg: &Config,
    world: &World,
    dt: f64,
    n: usize,
    pose: impl Fn(f64) -> Pose,
    yaw_rate_flu: impl Fn(f64) -> f64,
) -> Vec<(Pose, Estimate)> {
    let g = ScanGeometry::utm30lx();
    let mut loc = Localizer::new(cfg, g, ScanGeometry::urg04lx());
    (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            let p = pose(t);
            let scan = world.scan(&g, &cfg.horizontal_mount, &p, t, UTM_NOISE, k as u64 + 1);
            let att = Attitude {
                roll: 0.0,
                pitch: 0.0,
                yaw_rate: Some(-yaw_rate_flu(t)),
            };
            (p, loc.process_horizontal(&scan, att))
        })
        .collect()
}

#[test]
fn keyframes_stop_hover_drift() {
    let hover = |_t: f64| Pose {
        x: 4.0,
        y: 2.5,
        z: 1.0,
        yaw: 0.1,
        ..Pose::default()
    };
    let world = World::office();
    let drift = |keyframes: bool| {
        let cfg = Config {
            keyframes,
            ..Config::default()
        };
        let out = run(&cfg, &world, 0.025, 1200, hover, |_| 0.0);
        // Drift: where the mean of the last 5 s has wandered to (single frames are noisier).
        let tail = &out[1000..];
        let n = tail.len() as f64;
        let (mx, my) = tail
            .iter()
            .fold((0.0, 0.0), |(x, y), (_, e)| (x + e.x / n, y + e.y / n));
        f64::hypot(mx, my)
    };
    let (kf, f2f) = (drift(true), drift(false));
    eprintln!("30 s hover: keyframe drift {kf:.4} m, frame-to-frame drift {f2f:.4} m");
    assert!(kf < 0.005, "keyframe drift {kf}");
    assert!(kf < f2f, "keyframes {kf} should beat frame-to-frame {f2f}");
}

#[test]
fn corridor_holds_its_long_axis_and_tracks_across() {
    // Two walls 2 m apart, ends far beyond 30 m: lines only along x, no corners.
    let world = World {
        walls: vec![[[-200.0, 0.0], [200.0, 0.0]], [[-200.0, 2.0], [200.0, 2.0]]],
        ceiling_m: 3.0,
        ..World::default()
    };
    let pose = |t: f64| Pose {
        x: 0.2 * t,
        y: 1.0 + 0.3 * (0.5 * t).sin(),
        z: 1.0,
        ..Pose::default()
    };
    let out = run(&Config::default(), &world, 0.025, 200, pose, |_| 0.0);
    for (p, e) in &out {
        assert!(e.heading_ok && e.points_matched == 0);
        assert!(
            (e.y - (p.y - 1.0)).abs() < 0.01,
            "across: {} vs {}",
            e.y,
            p.y - 1.0
        );
        assert!(
            e.x.is_finite() && e.x.abs() < 0.05,
            "along: held from a rest start, got {}",
            e.x
        );
    }
    assert!(out.iter().skip(1).all(|(_, e)| e.lines_matched >= 2));
}

#[test]
fn fast_turns_alias_by_alpha_without_gyro_and_track_with_it() {
    // 10 Hz scans (the paper's rate) and a 9 rad/s turn: 52 degrees per frame, above alpha/2.
    let rate = 9.0;
    let pose = move |t: f64| Pose {
        x: 4.0,
        y: 2.5,
        z: 1.0,
        yaw: 0.2 + rate * t,
        ..Pose::default()
    };
    let world = World::office();
    // Static scans here (no sweep), so no de-skew either.
    let mut cfg = Config {
        gyro_prediction: false,
        deskew: false,
        ..Config::default()
    };
    let plain = run(&cfg, &world, 0.1, 6, pose, |_| rate);
    for (k, (p, e)) in plain.iter().enumerate().skip(1) {
        let err = wrap_pi(e.yaw - (p.yaw - 0.2) - 0.2);
        let want = wrap_pi(-(k as f64) * std::f64::consts::FRAC_PI_2);
        assert!(
            wrap_pi(err - want).abs() < 0.01,
            "frame {k}: error {err} expected {want}"
        );
    }
    cfg.gyro_prediction = true;
    let aided = run(&cfg, &world, 0.1, 6, pose, |_| rate);
    for (p, e) in &aided {
        assert!(
            wrap_pi(e.yaw - p.yaw).abs() < 0.01,
            "{} vs {}",
            e.yaw,
            p.yaw
        );
        assert!(e.x.hypot(e.y) < 0.05, "position {} {}", e.x, e.y);
    }
}

#[test]
fn tilted_scan_plane_hitting_the_floor_is_not_a_wall() {
    // Nose down 0.15 rad at 1 m: forward beams meet the floor 6.6 m ahead, before the far wall,
    // in a straight line across the heading that travels with the vehicle.
    // The pose holds the tilt at constant speed, which no multirotor does (0.15 rad is 1.5 m/s^2
    // of thrust): the tilt-acceleration prediction is off here, so it does not blur the point.
    let cfg = Config {
        tilt_acceleration: false,
        ..Config::default()
    };
    let (gh, gv) = (ScanGeometry::utm30lx(), ScanGeometry::urg04lx());
    let mut world = World {
        ceiling_m: 3.0,
        ..World::default()
    };
    world.add_box([0.0, 0.0], [14.0, 6.0]);
    world.add_box([5.0, 1.0], [5.4, 1.4]); // a pillar: what tells x once the back wall is gone
    let pose = |t: f64| Pose {
        x: 2.0 + 0.4 * t,
        y: 3.0,
        z: 1.0,
        pitch: 0.15,
        ..Pose::default()
    };
    let mut errs = [0.0f64; 2];
    for (i, with_height) in [false, true].into_iter().enumerate() {
        let mut loc = Localizer::new(&cfg, gh, gv);
        for k in 0..200 {
            let t = k as f64 * 0.025;
            let p = pose(t);
            // MAVLink pitch is nose-up positive: the FLU nose-down 0.15 is -0.15.
            let att = Attitude {
                roll: 0.0,
                pitch: -p.pitch,
                yaw_rate: Some(0.0),
            };
            if with_height && k % 4 == 0 {
                loc.process_vertical(
                    &world.scan(&gv, &cfg.vertical_mount, &p, t, URG_NOISE, k),
                    att,
                );
            }
            let e = loc.process_horizontal(
                &world.scan(&gh, &cfg.horizontal_mount, &p, t, UTM_NOISE, k),
                att,
            );
            errs[i] = errs[i].max((e.x - (p.x - 2.0)).abs() + e.y.abs());
        }
    }
    eprintln!(
        "tilted: error without height {:.3}, with {:.3}",
        errs[0], errs[1]
    );
    assert!(errs[1] < 0.05, "with the floor filter: {}", errs[1]);
    assert!(
        errs[0] > 0.3,
        "the floor line should mislead without a height: {}",
        errs[0]
    );
}

#[test]
fn deskew_keeps_heading_while_turning_fast() {
    // 2 rad/s while sliding at 0.5 m/s, each beam cast at its own acquisition time.
    let (gh, gv) = (ScanGeometry::utm30lx(), ScanGeometry::urg04lx());
    let world = World::office();
    let pose = |t: f64| Pose {
        x: 3.0 + 0.5 * t,
        y: 2.5,
        z: 1.0,
        yaw: 0.1 + 2.0 * t,
        ..Pose::default()
    };
    let worst = |deskew: bool| {
        let cfg = Config {
            deskew,
            ..Config::default()
        };
        let mut loc = Localizer::new(&cfg, gh, gv);
        let mut worst = (0.0f64, 0.0f64);
        for k in 0..80 {
            let t = k as f64 * 0.025;
            let scan = world.swept_scan(&gh, &cfg.horizontal_mount, &pose, t, UTM_NOISE, k);
            let e = loc.process_horizontal(
                &scan,
                Attitude {
                    yaw_rate: Some(-2.0),
                    ..Attitude::default()
                },
            );
            let p = pose(t);
            worst.0 = worst.0.max(wrap_pi(e.yaw - p.yaw).abs());
            worst.1 = worst.1.max((e.x - (p.x - 3.0)).hypot(e.y));
        }
        worst
    };
    let (plain, fixed) = (worst(false), worst(true));
    eprintln!("turning: yaw/pos error without deskew {plain:?}, with {fixed:?}");
    assert!(fixed.0 < 0.2f64.to_radians() && fixed.1 < 0.03, "{fixed:?}");
    assert!(fixed.0 < plain.0);
}

#[test]
fn clutter_round_pillar_and_off_grid_screens() {
    // As the clutter scenario: 12 m x 9 m, a round pillar (a 32-gon), screens at 20, 45 and
    // 70 degrees, shelves; heading must reject the off-grid walls and the pillar's facets.
    let mut world = World {
        ceiling_m: 2.8,
        ..World::default()
    };
    world.add_box([0.0, 0.0], [12.0, 9.0]);
    world.add_box([4.5, 0.0], [7.5, 0.4]);
    world.add_box([0.0, 6.0], [0.4, 8.0]);
    let n = 32;
    for k in 0..n {
        let a = |k: usize| std::f64::consts::TAU * k as f64 / n as f64;
        let p = |k: usize| [6.0 + 0.3 * a(k).cos(), 4.5 + 0.3 * a(k).sin()];
        world.walls.push([p(k), p((k + 1) % n)]);
    }
    world.walls.push([[0.0, 4.0], [1.2, 4.437]]);
    world.walls.push([[10.6, 3.6], [10.9, 4.42]]);
    world.walls.push([[1.0, 0.6], [1.6, 1.2]]);
    let pose = |t: f64| Pose {
        x: 3.0 + 0.5 * t,
        y: 3.0 + 0.3 * (0.6 * t).sin(),
        z: 1.0,
        yaw: 0.3 * (0.5 * t).sin(),
        ..Pose::default()
    };
    let rate = |t: f64| 0.15 * (0.5 * t).cos();
    let cfg = Config::default();
    let g = ScanGeometry::utm30lx();
    let mut loc = Localizer::new(&cfg, g, ScanGeometry::urg04lx());
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..400 {
        let t = k as f64 * 0.025;
        let scan = world.swept_scan(&g, &cfg.horizontal_mount, &pose, t, UTM_NOISE, k);
        let att = Attitude {
            yaw_rate: Some(-rate(t)),
            ..Attitude::default()
        };
        let e = loc.process_horizontal(&scan, att);
        let p = pose(t);
        worst.0 = worst.0.max(wrap_pi(e.yaw - p.yaw).abs());
        worst.1 = worst.1.max((e.x - (p.x - 3.0)).hypot(e.y - (p.y - 3.0)));
    }
    eprintln!(
        "clutter: yaw {:.3} deg, position {:.4} m",
        worst.0.to_degrees(),
        worst.1
    );
    assert!(worst.0 < 0.5f64.to_radians() && worst.1 < 0.05, "{worst:?}");
}

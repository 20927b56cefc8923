//! The judgement on made-up frames: what keeps trust, what loses it, what brings it back.

use super::*;

/// A wall of `n` points, `rms` off straight, 2 m long.
fn wall(n: usize, rms: f64) -> Line {
    Line {
        length: 2.0,
        rms,
        start: 0,
        end: n,
        ..Line::default()
    }
}

fn est(t: f64, x: f64, yaw: f64) -> Estimate {
    Estimate {
        t,
        x,
        z: 1.0,
        vx: 1.0,
        yaw,
        heading_ok: true,
        height_ok: true,
        points_matched: 4,
        lines_matched: 2,
        ..Estimate::default()
    }
}

fn frame<'a>(e: &'a Estimate, lines: &'a [Line], beams: usize) -> FrameEvidence<'a> {
    FrameEvidence {
        est: e,
        lines,
        valid_beams: beams,
        att: Attitude {
            yaw_rate: Some(0.0),
            ..Attitude::default()
        },
        autopilot_yaw: None,
    }
}

/// Cruise at 1 m/s for `until` seconds at 10 Hz, every frame on two clean walls.
fn cruise(i: &mut Integrity, until: f64) {
    let lines = [wall(500, 0.02), wall(400, 0.02)];
    for k in 0..=(until * 10.0).round() as usize {
        let t = k as f64 * 0.1;
        assert_eq!(
            i.judge(&frame(&est(t, t, 0.0), &lines, 1000)),
            Trust::Trusted
        );
    }
}

#[test]
fn clean_frames_stay_trusted_and_missing_beams_alone_do_not_matter() {
    let mut i = Integrity::new(&Config::default());
    cruise(&mut i, 2.0);
    // Six beams in ten missing: short straight lines, still trusted.
    let lines = [wall(100, 0.02), wall(100, 0.02)];
    let e = est(2.1, 2.1, 0.0);
    assert_eq!(i.judge(&frame(&e, &lines, 400)), Trust::Trusted);
}

#[test]
fn scattered_points_lose_trust_and_the_flight_gets_the_reckoning() {
    let mut i = Integrity::new(&Config::default());
    cruise(&mut i, 2.0);
    // Range noise: a third of the beams on lines, bent by 6 cm, and a pose 0.5 m off.
    let lines = [wall(300, 0.06)];
    let e = est(2.1, 2.6, 0.0);
    let Trust::Distrusted { belief, fly, why } = i.judge(&frame(&e, &lines, 1000)) else {
        panic!("trusted a scattered frame");
    };
    assert!(why.is_some_and(|w| w.contains("rms")));
    assert!(fly && !belief.heading_ok);
    // Dead-reckoned from 2.0 m at about 1 m/s, not the frame's 2.6 m.
    assert!((belief.x - 2.1).abs() < 0.02, "x {}", belief.x);
}

#[test]
fn trust_comes_back_only_after_a_second_of_agreeing_frames() {
    let mut i = Integrity::new(&Config::default());
    cruise(&mut i, 2.0);
    let lines = [wall(20, 0.02)];
    let e = est(2.1, 2.1, 0.0);
    assert!(matches!(
        i.judge(&frame(&e, &lines, 1000)),
        Trust::Distrusted { .. }
    ));
    let clean = [wall(500, 0.02), wall(400, 0.02)];
    let mut back = None;
    for k in 22..40 {
        let t = k as f64 * 0.1;
        // the reckoning coasts with drag: a frame on the commanded path stays near it
        let e = est(t, i.reckoning.map_or(t, |r| r.est.x) + 0.01, 0.0);
        if i.judge(&frame(&e, &clean, 1000)) == Trust::Trusted {
            back = Some(t);
            break;
        }
    }
    let back = back.expect("trust never came back");
    assert!((3.2 - 1e-9..=3.3 + 1e-9).contains(&back), "back at {back}");
}

#[test]
fn an_unseen_turn_near_the_alias_limit_without_the_autopilots_heading_leaves_nothing_to_fly_on() {
    let mut i = Integrity::new(&Config::default());
    cruise(&mut i, 2.0);
    let lines = [wall(500, 0.02), wall(400, 0.02)];
    // A 30 degree turn the gyro missed is within alpha/2 less the margin: trusted.
    let e = est(2.1, 2.1, 30f64.to_radians());
    assert_eq!(i.judge(&frame(&e, &lines, 1000)), Trust::Trusted);
    // 46 degrees more (the alias of a 44 degree turn the other way): not.
    let e = est(2.2, 2.2, -16f64.to_radians());
    let Trust::Distrusted { fly, why, .. } = i.judge(&frame(&e, &lines, 1000)) else {
        panic!("trusted an aliased heading");
    };
    assert!(!fly);
    assert!(why.is_some_and(|w| w.contains("gyro")));
}

#[test]
fn with_the_heading_in_doubt_the_autopilots_heading_aims_the_brakes() {
    let mut i = Integrity::new(&Config::default());
    cruise(&mut i, 2.0);
    let lines = [wall(500, 0.02), wall(400, 0.02)];
    // Turned by 44 degrees at once: the scans read the alias (-46), the autopilot the turn.
    let e = est(2.1, 2.1, -46f64.to_radians());
    let ev = FrameEvidence {
        autopilot_yaw: Some(44f64.to_radians()),
        ..frame(&e, &lines, 1000)
    };
    let Trust::Distrusted { belief, fly, .. } = i.judge(&ev) else {
        panic!("trusted an aliased heading");
    };
    assert!(fly);
    assert!(
        (belief.yaw - 44f64.to_radians()).abs() < 1e-9,
        "yaw {}",
        belief.yaw
    );
    // The localizer stays on the alias: it never agrees with the reckoning again.
    for k in 22..50 {
        let t = k as f64 * 0.1;
        let e = est(t, i.reckoning.map_or(t, |r| r.est.x), -46f64.to_radians());
        let ev = FrameEvidence {
            autopilot_yaw: Some(44f64.to_radians()),
            ..frame(&e, &lines, 1000)
        };
        assert_ne!(
            i.judge(&ev),
            Trust::Trusted,
            "trusted the alias again at {t}"
        );
    }
}

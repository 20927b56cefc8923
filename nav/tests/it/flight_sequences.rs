//! The mission sequencer against a fake PX4: the full sequence, refusals and retries, unsteady
//! estimates, scanner loss (hold, resume, land), autopilot failsafes, disarm in flight.

use orthonav::control::{Command, RefPoint};
use orthonav::flight::*;
use orthonav::localizer::Estimate;
use orthonav::mission::Mission;
use orthonav::reference::Waypoint;

/// Proportional guidance on a straight-line plan: enough to exercise the sequencing.
#[derive(Default)]
struct FakeGuidance {
    end: [f64; 3],
    resets: usize,
}

impl Guidance for FakeGuidance {
    fn control(&mut self, _dt: f64, r: &RefPoint, p: [f64; 3], _v: [f64; 3]) -> Command {
        Command {
            ax: r.p[0] - p[0],
            ay: r.p[1] - p[1],
            vz: r.v[2] + (r.p[2] - p[2]),
            yaw: r.yaw,
        }
    }
    fn reset(&mut self) {
        self.resets += 1;
    }
    fn plan(&mut self, _start: [f64; 3], _yaw: f64, wps: &[Waypoint]) {
        self.end = wps.last().map_or([0.0; 3], |w| w.p);
    }
    fn reference(&self, _t: f64) -> RefPoint {
        RefPoint {
            p: self.end,
            ..Default::default()
        }
    }
    fn duration(&self) -> f64 {
        2.0
    }
}

fn mission() -> Mission {
    Mission::from_toml(
        "takeoff_height_m = 1.0\nclimb_speed_mps = 0.5\nland_speed_mps = 0.3\n\
         [[waypoint]]\nx = 1.0\ny = 0.0\nz = 1.0\nyaw_deg = 0.0\nspeed_mps = 0.5\nhold_s = 0.0\n",
    )
    .unwrap()
}

fn est(z: f64) -> Estimate {
    Estimate {
        z,
        heading_ok: true,
        height_ok: true,
        ..Default::default()
    }
}

/// A fake PX4: accepts OFFBOARD and arming, lands when told to disarm.
struct FakePx4 {
    status: AutopilotStatus,
    refuse_offboard: bool,
}

impl FakePx4 {
    fn new() -> Self {
        FakePx4 {
            status: AutopilotStatus {
                heartbeat_seen: true,
                landed: LandedState::OnGround,
                ..Default::default()
            },
            refuse_offboard: false,
        }
    }
    fn apply(&mut self, cmd: Option<FlightCommand>) {
        self.status.acks.clear();
        let Some(cmd) = cmd else { return };
        let result = match cmd {
            FlightCommand::SetOffboard if self.refuse_offboard => 1,
            FlightCommand::SetOffboard => {
                self.status.main_mode = PX4_MAIN_MODE_OFFBOARD;
                0
            }
            FlightCommand::Arm => {
                self.status.armed = true;
                self.status.landed = LandedState::InAir;
                0
            }
            FlightCommand::Disarm => {
                self.status.armed = false;
                0
            }
            FlightCommand::Land => 0,
        };
        self.status.acks.push(Ack {
            command: cmd.mav_cmd(),
            result,
        });
    }
}

/// Fly with a perfect vehicle that follows the commanded vertical speed.
fn run(px4: &mut FakePx4, frames: usize) -> (Flight<FakeGuidance>, Vec<FlightOutput>) {
    let mut f = Flight::new(FlightConfig::default(), mission(), FakeGuidance::default());
    let mut z = 0.0;
    let mut outs = Vec::new();
    for i in 0..frames {
        let t = i as f64 * 0.025;
        let o = f.step(t, Some(&est(z)), &px4.status);
        if px4.status.armed {
            z = (z + o.setpoint.vz * 0.025).max(0.0);
        }
        if f.phase() == Phase::Land && z <= 0.0 {
            px4.status.landed = LandedState::OnGround;
        }
        px4.apply(o.command);
        outs.push(o);
        if matches!(f.phase(), Phase::Done | Phase::Failed) {
            break;
        }
    }
    (f, outs)
}

/// Step the flight on a level estimate at 40 Hz until it is taking off, the autopilot taking its
/// commands; the time of the next step.
fn to_takeoff<G: Guidance>(f: &mut Flight<G>, px4: &mut FakePx4) -> f64 {
    let mut t = 0.0;
    while f.phase() != Phase::Takeoff {
        let o = f.step(t, Some(&est(0.0)), &px4.status);
        px4.apply(o.command);
        t += 0.025;
        assert!(t < 10.0, "no take-off within 10 s");
    }
    t
}

#[test]
fn full_mission_sequence() {
    let mut px4 = FakePx4::new();
    let (f, outs) = run(&mut px4, 4000);
    assert_eq!(f.phase(), Phase::Done, "{:?}", f.failure());
    let mut phases: Vec<Phase> = outs.iter().map(|o| o.phase).collect();
    phases.dedup();
    assert_eq!(
        phases,
        vec![
            Phase::WaitEstimate,
            Phase::StreamSetpoints,
            Phase::RequestOffboard,
            Phase::Arm,
            Phase::Takeoff,
            Phase::Fly,
            Phase::Land,
            Phase::Disarm,
            Phase::Done
        ]
    );
    let cmds: Vec<FlightCommand> = outs.iter().filter_map(|o| o.command).collect();
    assert_eq!(
        cmds,
        vec![
            FlightCommand::SetOffboard,
            FlightCommand::Arm,
            FlightCommand::Disarm
        ]
    );
    // Setpoints stream for the configured second of scan time before OFFBOARD is asked.
    let first_stream = outs
        .iter()
        .position(|o| o.phase == Phase::StreamSetpoints)
        .unwrap();
    let offboard = outs
        .iter()
        .position(|o| o.command == Some(FlightCommand::SetOffboard))
        .unwrap();
    assert!((offboard - first_stream) as f64 * 0.025 >= 1.0 - 1e-9);
}

#[test]
fn refused_offboard_is_retried_then_abandoned() {
    let mut px4 = FakePx4::new();
    px4.refuse_offboard = true;
    let (f, outs) = run(&mut px4, 4000);
    assert_eq!(f.phase(), Phase::Failed);
    let sends = outs
        .iter()
        .filter(|o| o.command == Some(FlightCommand::SetOffboard))
        .count();
    assert_eq!(sends, 5);
    assert!(outs
        .iter()
        .any(|o| o.report.as_deref().is_some_and(|r| r.contains("refused"))));
    assert!(f.failure().is_some_and(|w| w.contains("SetOffboard")));
}

#[test]
fn on_the_ground_a_flickering_floor_does_not_block_and_a_dead_scanner_does() {
    let px4 = FakePx4::new();
    let mut f = Flight::new(FlightConfig::default(), mission(), FakeGuidance::default());
    for i in 0..30 {
        let mut e = est(0.001);
        e.height_ok = i % 2 == 0;
        f.step(i as f64 * 0.025, Some(&e), &px4.status);
    }
    assert_eq!(f.phase(), Phase::StreamSetpoints);
    let mut f = Flight::new(FlightConfig::default(), mission(), FakeGuidance::default());
    f.set_vertical_alive(false);
    for i in 0..30 {
        f.step(i as f64 * 0.025, Some(&est(0.001)), &px4.status);
    }
    assert_eq!(f.phase(), Phase::WaitEstimate);
}

#[test]
fn unsteady_estimate_waits() {
    let px4 = FakePx4::new();
    let mut f = Flight::new(FlightConfig::default(), mission(), FakeGuidance::default());
    for i in 0..100 {
        let mut e = est(0.0);
        e.heading_ok = i % 10 != 0;
        f.step(i as f64 * 0.025, Some(&e), &px4.status);
    }
    assert_eq!(f.phase(), Phase::WaitEstimate);
}

#[test]
fn lost_scanner_in_the_air_holds_then_lands() {
    let mut px4 = FakePx4::new();
    let mut f = Flight::new(FlightConfig::default(), mission(), FakeGuidance::default());
    let mut t = to_takeoff(&mut f, &mut px4);
    // The scanner goes silent: steps come from the autopilot's clock only.
    let mut seen = Vec::new();
    for _ in 0..200 {
        let o = f.step(t, None, &px4.status);
        seen.push(o.phase);
        t += 0.025;
    }
    assert!(seen.contains(&Phase::Hold));
    assert_eq!(f.phase(), Phase::Land);
    let o = f.step(t, None, &px4.status);
    assert!(o.setpoint.vz < 0.0);
    assert_eq!((o.setpoint.ax, o.setpoint.ay), (0.0, 0.0));
}

#[test]
fn short_scanner_loss_resumes_the_flight() {
    let mut px4 = FakePx4::new();
    let mut f = Flight::new(FlightConfig::default(), mission(), FakeGuidance::default());
    let mut t = to_takeoff(&mut f, &mut px4);
    let takeoff_at = t;
    for _ in 0..5 {
        f.step(t, Some(&est(0.1)), &px4.status);
        t += 0.025;
    }
    // One second without scans (a USB re-enumeration), then scans again.
    let mut phases = Vec::new();
    for _ in 0..10 {
        phases.push(f.step(t, None, &px4.status).phase);
        t += 0.1;
    }
    assert_eq!(f.phase(), Phase::Hold);
    for _ in 0..20 {
        phases.push(f.step(t, Some(&est(0.2)), &px4.status).phase);
        t += 0.025;
    }
    assert_eq!(f.phase(), Phase::Takeoff);
    // The climb reference continues from where it paused: about 0.4 s of climbing at
    // 0.5 m/s (ramp 0.2 m, vz = 0.5 + ramp - z ~ 0.5), not the 1.9 s since take-off
    // (ramp 0.95 m, vz ~ 1.25).
    let o = f.step(t, Some(&est(0.2)), &px4.status);
    assert!(t - takeoff_at > 1.5);
    assert!(
        o.setpoint.vz > 0.3 && o.setpoint.vz < 0.8,
        "{:?}",
        o.setpoint
    );
}

#[test]
fn autopilot_failsafe_out_of_offboard_lands_and_fails() {
    let mut px4 = FakePx4::new();
    let mut f = Flight::new(FlightConfig::default(), mission(), FakeGuidance::default());
    let mut t = to_takeoff(&mut f, &mut px4);
    // PX4 switches to AUTO.LAND (main mode 4) on its own.
    px4.status.main_mode = 4;
    let mut reports = Vec::new();
    for _ in 0..60 {
        let o = f.step(t, Some(&est(0.5)), &px4.status);
        reports.extend(o.report);
        t += 0.025;
    }
    assert_eq!(f.phase(), Phase::Land);
    assert!(
        reports.iter().any(|r| r.contains("left OFFBOARD")),
        "{reports:?}"
    );
    // It lands and disarms by itself: the run ends as a failure that says why.
    px4.status.armed = false;
    px4.status.landed = LandedState::OnGround;
    for _ in 0..5 {
        f.step(t, Some(&est(0.0)), &px4.status);
        t += 0.025;
    }
    assert_eq!(f.phase(), Phase::Failed);
    assert!(f.failure().is_some_and(|w| w.contains("left OFFBOARD")));
}

#[test]
fn disarm_in_flight_is_a_failure() {
    let mut px4 = FakePx4::new();
    let mut f = Flight::new(FlightConfig::default(), mission(), FakeGuidance::default());
    let t = to_takeoff(&mut f, &mut px4);
    px4.status.armed = false;
    let o = f.step(t, Some(&est(0.3)), &px4.status);
    assert_eq!(o.phase, Phase::Failed);
    assert!(o.report.unwrap().contains("disarmed"));
}

#[test]
fn hold_brakes_on_the_dead_reckoned_estimate_while_the_scanner_is_silent() {
    // A guidance that damps velocity, as the RPT does on a reference at rest.
    struct Damping;
    impl Guidance for Damping {
        fn control(&mut self, _dt: f64, r: &RefPoint, p: [f64; 3], v: [f64; 3]) -> Command {
            Command {
                ax: (r.p[0] - p[0]) - 2.0 * v[0],
                ay: (r.p[1] - p[1]) - 2.0 * v[1],
                vz: r.p[2] - p[2],
                yaw: r.yaw,
            }
        }
        fn reset(&mut self) {}
        fn plan(&mut self, _s: [f64; 3], _y: f64, _w: &[Waypoint]) {}
        fn reference(&self, _t: f64) -> RefPoint {
            RefPoint::default()
        }
        fn duration(&self) -> f64 {
            100.0
        }
    }
    let mut px4 = FakePx4::new();
    let mut f = Flight::new(FlightConfig::default(), mission(), Damping);
    let mut t = to_takeoff(&mut f, &mut px4);
    for _ in 0..5 {
        f.step(t, Some(&est(0.5)), &px4.status);
        t += 0.025;
    }
    // Silent scanner, the vehicle coasting forward at 1 m/s by dead reckoning.
    let coasting = |x: f64| Estimate {
        x,
        vx: 1.0,
        z: 0.5,
        ..Default::default()
    };
    let mut last = None;
    for k in 0..10 {
        f.set_coast(Some(coasting(k as f64 * 0.1)));
        last = Some(f.step(t, None, &px4.status));
        t += 0.1;
    }
    let o = last.unwrap();
    assert_eq!(f.phase(), Phase::Hold);
    assert!(o.setpoint.ax < -1.0, "brakes: {:?}", o.setpoint);
    // Without one (beyond its bound) Hold commands a level attitude, as before.
    f.set_coast(None);
    let o = f.step(t, None, &px4.status);
    assert_eq!((o.setpoint.ax, o.setpoint.ay), (0.0, 0.0));
}

//! Mission sequencing as a pure state machine (docs/METHOD.md section 5 step 10).
//!
//! WaitEstimate -> StreamSetpoints -> RequestOffboard -> Arm -> Takeoff -> Fly -> Land -> Disarm
//! -> Done. Time is the scan timeline (seconds) given with every step, never the wall clock, so a
//! replay of the same bytes takes the same decisions. Commands are retried on that timeline
//! until the autopilot's HEARTBEAT shows their effect; a COMMAND_ACK refusal is reported.
//!
//! The controller and reference generator are behind [`Guidance`] so this machine is tested
//! with a fake autopilot and a trivial guidance, independently of the method's modules.

mod guidance;
mod link;
mod phases;

pub use guidance::{Guidance, MethodGuidance};
pub use link::{
    Ack, AutopilotStatus, FlightCommand, LandedState, MAV_CMD_COMPONENT_ARM_DISARM,
    MAV_CMD_DO_SET_MODE, MAV_CMD_NAV_LAND, MAV_RESULT_ACCEPTED, PX4_MAIN_MODE_OFFBOARD,
};

use crate::control::{Command, RefPoint};
use crate::localizer::Estimate;
use crate::mission::Mission;

/// The tuning of the sequencing.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightConfig {
    /// Consecutive frames with heading and height both good before setpoints are streamed.
    pub steady_frames: usize,
    /// Frames in a row without a good estimate tolerated between streaming and take-off.
    pub preflight_bad_frames: usize,
    /// Setpoint streaming before OFFBOARD is requested (PX4 wants recent setpoints), seconds.
    pub stream_before_offboard_s: f64,
    /// A command without its effect in HEARTBEAT after this long is sent again, seconds.
    pub command_timeout_s: f64,
    /// Sends of one command before the mission is abandoned.
    pub command_attempts: u32,
    /// Horizontal scanner (or floor) lost this long in the air: hold, seconds.
    pub lost_hold_s: f64,
    /// Out of OFFBOARD this long in the air: the autopilot has taken over; land, seconds.
    pub offboard_lost_s: f64,
    /// Good frames in a row that end a Hold and resume the interrupted phase.
    pub resume_frames: usize,
    /// Lost this long in the air: land blind, seconds.
    pub lost_land_s: f64,
    /// Below this height for `landed_hold_s` counts as landed, metres.
    pub landed_height_m: f64,
    pub landed_hold_s: f64,
    /// Below this height a missing floor is expected (see `height_usable`), metres.
    pub near_ground_m: f64,
    /// Take-off ends when within this of the take-off height, metres.
    pub takeoff_tolerance_m: f64,
    /// Acceleration limit of the reference, m/s^2.
    pub a_max: f64,
    /// Frame period assumed when two frames carry the same time.
    pub nominal_dt_s: f64,
}

impl Default for FlightConfig {
    fn default() -> Self {
        FlightConfig {
            steady_frames: 20,
            preflight_bad_frames: 10,
            stream_before_offboard_s: 1.0,
            command_timeout_s: 1.0,
            command_attempts: 5,
            lost_hold_s: 0.5,
            lost_land_s: 3.0,
            resume_frames: 10,
            offboard_lost_s: 1.0,
            landed_height_m: 0.05,
            landed_hold_s: 1.0,
            takeoff_tolerance_m: 0.1,
            near_ground_m: 0.15,
            a_max: 1.0,
            nominal_dt_s: 0.025,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    WaitEstimate,
    StreamSetpoints,
    RequestOffboard,
    Arm,
    Takeoff,
    Fly,
    Hold,
    Land,
    Disarm,
    Done,
    Failed,
}

/// The output of one step.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightOutput {
    pub setpoint: Command,
    pub command: Option<FlightCommand>,
    pub report: Option<String>,
    pub phase: Phase,
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    cmd: FlightCommand,
    sent_at: f64,
    attempts: u32,
}

/// The mission sequencer.
pub struct Flight<G: Guidance> {
    cfg: FlightConfig,
    mission: Mission,
    guidance: G,
    phase: Phase,
    phase_since: f64,
    steady: usize,
    bad_frames: usize,
    /// The phase Hold interrupted, its start and when the estimate was lost.
    held: Option<(Phase, f64, f64)>,
    vertical_alive: bool,
    offboard_lost_since: Option<f64>,
    /// Why the mission was abandoned for a landing, if it was.
    aborted: Option<String>,
    last_wait_report: f64,
    pending: Option<Pending>,
    last_t: Option<f64>,
    last_estimate: Option<Estimate>,
    last_estimate_t: f64,
    /// Where the take-off started (x, y) and its yaw.
    start: [f64; 3],
    start_yaw: f64,
    /// Reference position and yaw the landing holds horizontally.
    land_ref: RefPoint,
    low_since: Option<f64>,
    failure: Option<String>,
    /// The localizer's dead-reckoned estimate while the horizontal scanner is silent: Hold
    /// and Land brake on it (beyond the paper); never a usable estimate.
    coast: Option<Estimate>,
    /// The height Hold keeps, from the last estimate before it.
    hold_z: f64,
}

impl<G: Guidance> Flight<G> {
    pub fn new(cfg: FlightConfig, mission: Mission, guidance: G) -> Self {
        Flight {
            cfg,
            mission,
            guidance,
            phase: Phase::WaitEstimate,
            phase_since: 0.0,
            steady: 0,
            bad_frames: 0,
            held: None,
            vertical_alive: true,
            offboard_lost_since: None,
            aborted: None,
            last_wait_report: f64::NEG_INFINITY,
            pending: None,
            last_t: None,
            last_estimate: None,
            last_estimate_t: 0.0,
            start: [0.0; 3],
            start_yaw: 0.0,
            land_ref: RefPoint::default(),
            low_since: None,
            failure: None,
            coast: None,
            hold_z: 0.0,
        }
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Why the mission failed, if it did.
    pub fn failure(&self) -> Option<&str> {
        self.failure.as_deref()
    }

    /// One step at scan time `t`. `estimate` is `None` when no horizontal frame was processed
    /// (the scanner is silent and `t` comes from the autopilot's clock mapped onto scan time).
    /// The checks that hold in every phase come first, then the phase's own step.
    pub fn step(
        &mut self,
        t: f64,
        estimate: Option<&Estimate>,
        ap: &AutopilotStatus,
    ) -> FlightOutput {
        let dt = self.advance_clock(t);
        let good = self.take_estimate(t, estimate);
        let mut out = self.idle_output();
        if self.disarmed_in_flight(ap) {
            self.fail(t, "the autopilot disarmed in flight", &mut out);
            return out;
        }
        if self.follow_failsafe(t, ap, &mut out) {
            return self.finish(out);
        }
        self.hold_if_lost(t, &mut out);
        match self.phase {
            Phase::WaitEstimate => self.wait_estimate(t, estimate, good, &mut out),
            Phase::StreamSetpoints | Phase::RequestOffboard | Phase::Arm => {
                self.pre_flight(t, good, ap, &mut out)
            }
            Phase::Takeoff => self.takeoff(t, dt, estimate.copied(), &mut out),
            Phase::Fly => self.fly(t, dt, estimate.copied(), &mut out),
            Phase::Hold => self.hold(t, dt, estimate.copied(), good, &mut out),
            Phase::Land => self.land(t, dt, estimate.copied(), ap, &mut out),
            Phase::Disarm => self.disarm(t, ap, &mut out),
            Phase::Done | Phase::Failed => {}
        }
        self.finish(out)
    }

    /// Time since the previous step, the nominal frame period when time did not advance.
    fn advance_clock(&mut self, t: f64) -> f64 {
        let dt = match self.last_t {
            Some(prev) if t > prev => t - prev,
            _ => self.cfg.nominal_dt_s,
        };
        self.last_t = Some(t);
        dt
    }

    /// Remember the frame's estimate; returns it when good enough to fly on. On the ground any
    /// estimate counts as fresh, in the air only a good one.
    fn take_estimate(&mut self, t: f64, estimate: Option<&Estimate>) -> Option<Estimate> {
        let good = estimate
            .filter(|e| e.heading_ok && self.height_usable(e))
            .copied();
        if let Some(e) = estimate {
            self.last_estimate = Some(*e);
        }
        if good.is_some() || (estimate.is_some() && !self.airborne()) {
            self.last_estimate_t = t;
        }
        good
    }

    /// Level, holding the last yaw, no command: what a phase sends unless it says otherwise.
    fn idle_output(&self) -> FlightOutput {
        FlightOutput {
            setpoint: self.level_setpoint(),
            command: None,
            report: None,
            phase: self.phase,
        }
    }

    fn disarmed_in_flight(&self, ap: &AutopilotStatus) -> bool {
        self.airborne() && !ap.armed && ap.heartbeat_seen && self.phase != Phase::Land
    }

    /// A failsafe of the autopilot (position loss, offboard loss) takes it out of OFFBOARD;
    /// fighting it could be worse than the failsafe, so follow it down and report why.
    /// True when the step ends here with the landing.
    fn follow_failsafe(&mut self, t: f64, ap: &AutopilotStatus, out: &mut FlightOutput) -> bool {
        if !(matches!(self.phase, Phase::Takeoff | Phase::Fly | Phase::Hold) && ap.heartbeat_seen) {
            return false;
        }
        if ap.main_mode == PX4_MAIN_MODE_OFFBOARD {
            self.offboard_lost_since = None;
            return false;
        }
        let since = *self.offboard_lost_since.get_or_insert(t);
        if t - since >= self.cfg.offboard_lost_s {
            let why = format!("the autopilot left OFFBOARD (main mode {})", ap.main_mode);
            self.abort_to_land(t, &why, out);
            return true;
        }
        false
    }

    /// Take-off and flight without a usable estimate for too long: hold. Landing goes on
    /// without an estimate (the descent is commanded open-loop).
    fn hold_if_lost(&mut self, t: f64, out: &mut FlightOutput) {
        if matches!(self.phase, Phase::Takeoff | Phase::Fly)
            && t - self.last_estimate_t > self.cfg.lost_hold_s
        {
            self.held = Some((self.phase, self.phase_since, self.last_estimate_t));
            self.hold_z = self
                .last_estimate
                .map_or(self.mission.takeoff_height_m, |e| e.z);
            self.steady = 0;
            self.enter(Phase::Hold, t);
            out.report = Some(format!(
                "no usable estimate for {:.2} s (scanner or floor lost): holding",
                t - self.last_estimate_t
            ));
        }
    }

    /// The dead-reckoned estimate for the steps while the horizontal scanner is silent
    /// (`None` with every frame, or when its uncertainty is past flying on).
    pub fn set_coast(&mut self, coast: Option<Estimate>) {
        self.coast = coast;
    }

    /// Tell whether the vertical scanner is delivering scans (the caller knows, the estimate
    /// only carries the last height).
    pub fn set_vertical_alive(&mut self, alive: bool) {
        self.vertical_alive = alive;
    }

    /// A height the sequencing may rely on: the localizer found the floor, or the vehicle is
    /// near the ground, where the floor lies at the body origin's depth and a floor detector
    /// that wants a positive depth flickers with the noise; the vertical scanner must be alive.
    fn height_usable(&self, e: &Estimate) -> bool {
        self.vertical_alive && (e.height_ok || e.z < self.cfg.near_ground_m)
    }

    fn finish(&self, mut out: FlightOutput) -> FlightOutput {
        out.phase = self.phase;
        out
    }

    fn airborne(&self) -> bool {
        matches!(
            self.phase,
            Phase::Takeoff | Phase::Fly | Phase::Hold | Phase::Land
        )
    }

    fn level_setpoint(&self) -> Command {
        Command {
            ax: 0.0,
            ay: 0.0,
            vz: 0.0,
            yaw: self.last_estimate.map_or(0.0, |e| e.yaw),
        }
    }

    fn control(&mut self, dt: f64, r: &RefPoint, e: &Estimate) -> Command {
        self.guidance
            .control(dt, r, [e.x, e.y, e.z], [e.vx, e.vy, e.vz])
    }

    fn enter(&mut self, phase: Phase, t: f64) {
        self.phase = phase;
        self.phase_since = t;
        self.low_since = None;
    }

    /// Land where the vehicle is, and remember why so the end is reported as a failure.
    fn abort_to_land(&mut self, t: f64, why: &str, out: &mut FlightOutput) {
        self.held = None;
        if let Some(e) = self.last_estimate {
            self.land_ref = RefPoint {
                p: [e.x, e.y, e.z],
                v: [0.0; 3],
                a: [0.0; 3],
                yaw: e.yaw,
            };
        }
        self.aborted = Some(why.to_string());
        self.enter(Phase::Land, t);
        out.report = Some(format!("{why}: landing"));
    }

    fn fail(&mut self, t: f64, why: &str, out: &mut FlightOutput) {
        self.failure = Some(why.to_string());
        self.enter(Phase::Failed, t);
        out.report = Some(format!("mission failed: {why}"));
        out.phase = Phase::Failed;
    }
}

//! Mission sequencing as a pure state machine (DESIGN.md section 5 step 10).
//!
//! WaitEstimate -> StreamSetpoints -> RequestOffboard -> Arm -> Takeoff -> Fly -> Land -> Disarm
//! -> Done. Time is the scan timeline (seconds) given with every step, never the wall clock, so a
//! replay of the same bytes takes the same decisions. Commands are retried on that timeline
//! until the autopilot's HEARTBEAT shows their effect; a COMMAND_ACK refusal is reported.
//!
//! The controller and reference generator are behind [`Guidance`] so this machine is tested
//! with a fake autopilot and a trivial guidance, independently of the method's modules.

use crate::control::{Command, RefPoint, Rpt};
use crate::localizer::Estimate;
use crate::mission::Mission;
use crate::reference::{Reference, Waypoint};

/// MAVLink command ids used here (MAV_CMD).
pub const MAV_CMD_DO_SET_MODE: u16 = 176;
pub const MAV_CMD_COMPONENT_ARM_DISARM: u16 = 400;
pub const MAV_CMD_NAV_LAND: u16 = 21;
/// PX4 main mode OFFBOARD in `(custom_mode >> 16) & 0xff` (MAVLINK_NOTES section 1).
pub const PX4_MAIN_MODE_OFFBOARD: u8 = 6;
/// MAV_RESULT_ACCEPTED.
pub const MAV_RESULT_ACCEPTED: u8 = 0;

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

/// PX4's landed state from EXTENDED_SYS_STATE.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LandedState {
    #[default]
    Unknown,
    OnGround,
    InAir,
    Takeoff,
    Landing,
}

/// One COMMAND_ACK.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ack {
    pub command: u16,
    pub result: u8,
}

/// What the autopilot has told so far (newest values) plus the acks since the previous step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AutopilotStatus {
    pub heartbeat_seen: bool,
    pub armed: bool,
    /// PX4 main mode, `(custom_mode >> 16) & 0xff`.
    pub main_mode: u8,
    pub landed: LandedState,
    pub acks: Vec<Ack>,
}

/// A command for the autopilot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlightCommand {
    SetOffboard,
    Arm,
    Disarm,
    Land,
}

impl FlightCommand {
    pub fn mav_cmd(self) -> u16 {
        match self {
            FlightCommand::SetOffboard => MAV_CMD_DO_SET_MODE,
            FlightCommand::Arm | FlightCommand::Disarm => MAV_CMD_COMPONENT_ARM_DISARM,
            FlightCommand::Land => MAV_CMD_NAV_LAND,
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

/// The controller and the reference the machine flies with.
pub trait Guidance {
    /// One control step.
    fn control(&mut self, dt: f64, r: &RefPoint, p: [f64; 3], v: [f64; 3]) -> Command;
    /// Clear integrators.
    fn reset(&mut self);
    /// Plan the waypoint reference from rest at `start`.
    fn plan(&mut self, start: [f64; 3], start_yaw: f64, waypoints: &[Waypoint]);
    /// The planned reference `t` seconds after its start.
    fn reference(&self, t: f64) -> RefPoint;
    /// Duration of the plan including holds.
    fn duration(&self) -> f64;
}

/// The method's RPT controller and reference generator.
pub struct MethodGuidance {
    rpt: Rpt,
    reference: Option<Reference>,
    a_max: f64,
}

impl MethodGuidance {
    pub fn new(rpt: Rpt, a_max: f64) -> Self {
        MethodGuidance {
            rpt,
            reference: None,
            a_max,
        }
    }
}

impl Guidance for MethodGuidance {
    fn control(&mut self, dt: f64, r: &RefPoint, p: [f64; 3], v: [f64; 3]) -> Command {
        self.rpt.update(dt, r, p, v)
    }
    fn reset(&mut self) {
        self.rpt.reset()
    }
    fn plan(&mut self, start: [f64; 3], start_yaw: f64, waypoints: &[Waypoint]) {
        self.reference = Some(Reference::new(start, start_yaw, waypoints, self.a_max));
    }
    fn reference(&self, t: f64) -> RefPoint {
        match &self.reference {
            Some(r) => r.at(t),
            None => RefPoint::default(),
        }
    }
    fn duration(&self) -> f64 {
        self.reference.as_ref().map_or(0.0, Reference::duration)
    }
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
    pub fn step(
        &mut self,
        t: f64,
        estimate: Option<&Estimate>,
        ap: &AutopilotStatus,
    ) -> FlightOutput {
        let dt = match self.last_t {
            Some(prev) if t > prev => t - prev,
            _ => self.cfg.nominal_dt_s,
        };
        self.last_t = Some(t);
        let good = estimate
            .filter(|e| e.heading_ok && self.height_usable(e))
            .copied();
        if let Some(e) = estimate {
            self.last_estimate = Some(*e);
        }
        if good.is_some() || (estimate.is_some() && !self.airborne()) {
            self.last_estimate_t = t;
        }
        let mut out = FlightOutput {
            setpoint: self.level_setpoint(),
            command: None,
            report: None,
            phase: self.phase,
        };

        if self.airborne() && !ap.armed && ap.heartbeat_seen && self.phase != Phase::Land {
            self.fail(t, "the autopilot disarmed in flight", &mut out);
            return out;
        }
        // A failsafe of the autopilot (position loss, offboard loss) takes it out of OFFBOARD;
        // fighting it could be worse than the failsafe, so follow it down and report why.
        if matches!(self.phase, Phase::Takeoff | Phase::Fly | Phase::Hold) && ap.heartbeat_seen {
            if ap.main_mode == PX4_MAIN_MODE_OFFBOARD {
                self.offboard_lost_since = None;
            } else {
                let since = *self.offboard_lost_since.get_or_insert(t);
                if t - since >= self.cfg.offboard_lost_s {
                    let why = format!("the autopilot left OFFBOARD (main mode {})", ap.main_mode);
                    self.abort_to_land(t, &why, &mut out);
                    return self.finish(out);
                }
            }
        }
        // Landing goes on without an estimate (the descent is commanded open-loop).
        if matches!(self.phase, Phase::Takeoff | Phase::Fly)
            && t - self.last_estimate_t > self.cfg.lost_hold_s
        {
            self.held = Some((self.phase, self.phase_since, self.last_estimate_t));
            self.steady = 0;
            self.enter(Phase::Hold, t);
            out.report = Some(format!(
                "no usable estimate for {:.2} s (scanner or floor lost): holding",
                t - self.last_estimate_t
            ));
        }

        match self.phase {
            Phase::WaitEstimate => {
                self.steady = if good.is_some() { self.steady + 1 } else { 0 };
                if let Some(e) = good {
                    out.setpoint.yaw = e.yaw;
                }
                // Say why the wait goes on, every few seconds of scan time.
                if t - self.last_wait_report >= 5.0 && self.steady == 0 {
                    self.last_wait_report = t;
                    out.report = Some(match estimate {
                        Some(e) => format!(
                            "waiting for a steady estimate (heading {}, height {})",
                            if e.heading_ok { "ok" } else { "coasting" },
                            if self.height_usable(e) {
                                "ok"
                            } else {
                                "no floor"
                            }
                        ),
                        None => "waiting for the horizontal scanner".into(),
                    });
                }
                if self.steady >= self.cfg.steady_frames {
                    self.enter(Phase::StreamSetpoints, t);
                    out.report = Some(format!(
                        "estimate steady for {} frames: streaming setpoints",
                        self.steady
                    ));
                }
            }
            Phase::StreamSetpoints | Phase::RequestOffboard | Phase::Arm => {
                if let Some(e) = good {
                    self.bad_frames = 0;
                    self.start = [e.x, e.y, e.z];
                    self.start_yaw = e.yaw;
                } else {
                    // A frame that coasted is normal; a run of them means the estimate is gone.
                    self.bad_frames += 1;
                    if self.bad_frames > self.cfg.preflight_bad_frames {
                        self.pending = None;
                        self.steady = 0;
                        self.bad_frames = 0;
                        self.enter(Phase::WaitEstimate, t);
                        out.report = Some("estimate lost before take-off: waiting again".into());
                        return self.finish(out);
                    }
                }
                out.setpoint.yaw = self.start_yaw;
                self.pre_flight(t, ap, &mut out);
            }
            // In the air a frame that coasted still steers (better than no control); only a
            // long run of them leads to Hold.
            Phase::Takeoff => {
                if let Some(e) = estimate.copied() {
                    let h = self.mission.takeoff_height_m;
                    let climb = self.mission.climb_speed_mps;
                    let ramp = (self.start[2] + climb * (t - self.phase_since)).min(h);
                    let r = RefPoint {
                        p: [self.start[0], self.start[1], ramp],
                        v: [0.0, 0.0, if ramp < h { climb } else { 0.0 }],
                        a: [0.0; 3],
                        yaw: self.start_yaw,
                    };
                    out.setpoint = self.control(dt, &r, &e);
                    if ramp >= h && (e.z - h).abs() < self.cfg.takeoff_tolerance_m {
                        let wps = self.mission.reference_waypoints();
                        self.guidance
                            .plan([self.start[0], self.start[1], h], self.start_yaw, &wps);
                        self.enter(Phase::Fly, t);
                        out.report = Some(format!("reached take-off height {h:.2} m: flying"));
                    }
                }
            }
            Phase::Fly => {
                if let Some(e) = estimate.copied() {
                    let tau = t - self.phase_since;
                    let r = self.guidance.reference(tau);
                    out.setpoint = self.control(dt, &r, &e);
                    if tau > self.guidance.duration() {
                        self.land_ref = RefPoint {
                            p: r.p,
                            v: [0.0; 3],
                            a: [0.0; 3],
                            yaw: r.yaw,
                        };
                        self.enter(Phase::Land, t);
                        out.report = Some("mission complete: landing".into());
                    }
                }
            }
            Phase::Hold => {
                if let Some(e) = self.last_estimate {
                    out.setpoint.yaw = e.yaw;
                }
                self.steady = if good.is_some() { self.steady + 1 } else { 0 };
                if let (Some((phase, since, lost_at)), true) =
                    (self.held, self.steady >= self.cfg.resume_frames)
                {
                    // Back before the landing deadline (a USB re-enumeration, a short stall):
                    // resume with the reference's clock shifted by the pause so it continues
                    // where it stopped instead of jumping ahead.
                    self.held = None;
                    self.enter(phase, t);
                    self.phase_since = since + (t - lost_at);
                    out.report = Some(format!("estimate back: resuming {phase:?}"));
                } else if t - self.phase_since >= self.cfg.lost_land_s - self.cfg.lost_hold_s {
                    self.abort_to_land(t, "the estimate stayed lost", &mut out);
                }
            }
            Phase::Land => self.land(t, dt, estimate.copied(), ap, &mut out),
            Phase::Disarm => {
                out.setpoint.vz = -self.mission.land_speed_mps;
                if !ap.armed && ap.heartbeat_seen {
                    self.pending = None;
                    if let Some(why) = self.aborted.take() {
                        self.fail(t, &format!("landed after aborting: {why}"), &mut out);
                    } else {
                        self.enter(Phase::Done, t);
                        out.report = Some("disarmed: mission done".into());
                    }
                } else {
                    self.command(t, FlightCommand::Disarm, ap, &mut out);
                }
            }
            Phase::Done | Phase::Failed => {}
        }
        self.finish(out)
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

    fn pre_flight(&mut self, t: f64, ap: &AutopilotStatus, out: &mut FlightOutput) {
        match self.phase {
            Phase::StreamSetpoints if t - self.phase_since >= self.cfg.stream_before_offboard_s => {
                self.enter(Phase::RequestOffboard, t);
                out.report = Some("requesting OFFBOARD".into());
                self.command(t, FlightCommand::SetOffboard, ap, out);
            }
            Phase::RequestOffboard => {
                if ap.main_mode == PX4_MAIN_MODE_OFFBOARD {
                    self.pending = None;
                    self.enter(Phase::Arm, t);
                    out.report = Some("autopilot in OFFBOARD: arming".into());
                    self.command(t, FlightCommand::Arm, ap, out);
                } else {
                    self.command(t, FlightCommand::SetOffboard, ap, out);
                }
            }
            Phase::Arm => {
                if ap.main_mode != PX4_MAIN_MODE_OFFBOARD {
                    self.pending = None;
                    self.enter(Phase::RequestOffboard, t);
                    out.report = Some("autopilot left OFFBOARD before arming: asking again".into());
                } else if ap.armed {
                    self.pending = None;
                    self.guidance.reset();
                    self.enter(Phase::Takeoff, t);
                    out.report = Some(format!(
                        "armed: taking off to {:.2} m",
                        self.mission.takeoff_height_m
                    ));
                } else {
                    self.command(t, FlightCommand::Arm, ap, out);
                }
            }
            _ => {}
        }
    }

    /// Send `cmd` now if it is not pending, or again after the timeout; give up after the
    /// configured attempts. Refusals in COMMAND_ACK are reported.
    fn command(
        &mut self,
        t: f64,
        cmd: FlightCommand,
        ap: &AutopilotStatus,
        out: &mut FlightOutput,
    ) {
        for ack in &ap.acks {
            if ack.command == cmd.mav_cmd() && ack.result != MAV_RESULT_ACCEPTED {
                out.report = Some(format!(
                    "autopilot refused {cmd:?} (MAV_RESULT {})",
                    ack.result
                ));
            }
        }
        match self.pending {
            Some(p) if p.cmd == cmd && t - p.sent_at < self.cfg.command_timeout_s => {}
            Some(p) if p.cmd == cmd && p.attempts >= self.cfg.command_attempts => {
                let why = format!("{cmd:?} had no effect after {} attempts", p.attempts);
                self.pending = None;
                self.fail(t, &why, out);
            }
            Some(p) if p.cmd == cmd => {
                self.pending = Some(Pending {
                    cmd,
                    sent_at: t,
                    attempts: p.attempts + 1,
                });
                out.command = Some(cmd);
            }
            _ => {
                self.pending = Some(Pending {
                    cmd,
                    sent_at: t,
                    attempts: 1,
                });
                out.command = Some(cmd);
            }
        }
    }

    fn land(
        &mut self,
        t: f64,
        dt: f64,
        est: Option<Estimate>,
        ap: &AutopilotStatus,
        out: &mut FlightOutput,
    ) {
        let descend = -self.mission.land_speed_mps;
        if let Some(e) = est {
            let r = RefPoint {
                p: [self.land_ref.p[0], self.land_ref.p[1], e.z],
                v: [0.0, 0.0, descend],
                a: [0.0; 3],
                yaw: self.land_ref.yaw,
            };
            out.setpoint = self.control(dt, &r, &e);
        } else {
            out.setpoint.yaw = self.land_ref.yaw;
        }
        // The vertical channel descends at the landing speed whatever the estimate says.
        out.setpoint.vz = descend;
        let height = est.filter(|e| self.height_usable(e));
        let low = height.is_some_and(|e| e.z < self.cfg.landed_height_m);
        if low {
            self.low_since.get_or_insert(t);
        } else if height.is_some() {
            self.low_since = None;
        }
        let low_long = self
            .low_since
            .is_some_and(|s| t - s >= self.cfg.landed_hold_s);
        let on_ground = ap.landed == LandedState::OnGround && t - self.phase_since >= 1.0;
        if low_long || on_ground || !ap.armed {
            self.enter(Phase::Disarm, t);
            out.report = Some(if on_ground {
                "autopilot reports on ground: disarming".to_string()
            } else if low_long {
                "below landing height: disarming".to_string()
            } else {
                "autopilot already disarmed".to_string()
            });
            if ap.armed {
                self.command(t, FlightCommand::Disarm, ap, out);
            }
        }
    }
}

//! The step of each phase: what it sends and when it hands over to the next.

use super::{
    AutopilotStatus, Flight, FlightCommand, FlightOutput, Guidance, LandedState, Pending, Phase,
    MAV_RESULT_ACCEPTED, PX4_MAIN_MODE_OFFBOARD,
};
use crate::control::RefPoint;
use crate::localizer::Estimate;

impl<G: Guidance> Flight<G> {
    pub(super) fn wait_estimate(
        &mut self,
        t: f64,
        estimate: Option<&Estimate>,
        good: Option<Estimate>,
        out: &mut FlightOutput,
    ) {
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

    /// Streaming, OFFBOARD and arming want the estimate to stay; the start pose follows it.
    pub(super) fn pre_flight(
        &mut self,
        t: f64,
        good: Option<Estimate>,
        ap: &AutopilotStatus,
        out: &mut FlightOutput,
    ) {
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
                return;
            }
        }
        out.setpoint.yaw = self.start_yaw;
        self.pre_flight_commands(t, ap, out);
    }

    // In the air a frame that coasted still steers (better than no control); only a long run
    // of them leads to Hold.
    pub(super) fn takeoff(
        &mut self,
        t: f64,
        dt: f64,
        estimate: Option<Estimate>,
        out: &mut FlightOutput,
    ) {
        if let Some(e) = estimate {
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

    pub(super) fn fly(
        &mut self,
        t: f64,
        dt: f64,
        estimate: Option<Estimate>,
        out: &mut FlightOutput,
    ) {
        if let Some(e) = estimate {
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

    pub(super) fn hold(
        &mut self,
        t: f64,
        dt: f64,
        estimate: Option<Estimate>,
        good: Option<Estimate>,
        out: &mut FlightOutput,
    ) {
        if let Some(e) = self.last_estimate {
            out.setpoint.yaw = e.yaw;
        }
        // Brake to a hover where the vehicle is, on the frame's estimate or, while the
        // scanner is silent, the dead-reckoned one (beyond the paper: level attitude alone
        // lets a vehicle at cruise speed coast on).
        if let Some(e) = estimate.or(self.coast) {
            let r = RefPoint {
                p: [e.x, e.y, self.hold_z],
                v: [0.0; 3],
                a: [0.0; 3],
                yaw: out.setpoint.yaw,
            };
            out.setpoint = self.control(dt, &r, &e);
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
            self.abort_to_land(t, "the estimate stayed lost", out);
        }
    }

    pub(super) fn disarm(&mut self, t: f64, ap: &AutopilotStatus, out: &mut FlightOutput) {
        out.setpoint.vz = -self.mission.land_speed_mps;
        if !ap.armed && ap.heartbeat_seen {
            self.pending = None;
            if let Some(why) = self.aborted.take() {
                self.fail(t, &format!("landed after aborting: {why}"), out);
            } else {
                self.enter(Phase::Done, t);
                out.report = Some("disarmed: mission done".into());
            }
        } else {
            self.command(t, FlightCommand::Disarm, ap, out);
        }
    }

    fn pre_flight_commands(&mut self, t: f64, ap: &AutopilotStatus, out: &mut FlightOutput) {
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

    pub(super) fn land(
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
        } else if let Some(e) = self.coast {
            // The scanner is silent: brake where the dead reckoning says the vehicle is.
            let r = RefPoint {
                p: [e.x, e.y, e.z],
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

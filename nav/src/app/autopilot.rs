//! The autopilot link: MAVLink 2 over a serial port, PX4 semantics (docs/MAVLINK.md sections 1, 4).
//!
//! Reads ATTITUDE (and HIGHRES_IMU's gyro if present), HEARTBEAT (PX4 main mode in
//! `(custom_mode >> 16) & 0xff`, armed in base_mode bit 128), EXTENDED_SYS_STATE, COMMAND_ACK and
//! STATUSTEXT. Sends HEARTBEAT as an onboard controller, VISION_POSITION_ESTIMATE and
//! SET_POSITION_TARGET_LOCAL_NED converted from the map frame NED-style (docs/CONTRACT.md:
//! x, -y, -z, -yaw), the mission's commands, and STATUSTEXT on failures.
//!
//! A link that fails (read or write error, hang-up) is reopened periodically, like a scanner:
//! meanwhile frames go on and their messages are dropped, so a USB glitch of the telemetry
//! cable does not end the program (the autopilot's own failsafes cover the gap).

use super::port::Port;
use mavlink::dialects::common::{
    MavAutopilot, MavCmd, MavFrame, MavMessage, MavModeFlag, MavSeverity, MavState, MavType,
    PositionTargetTypemask, COMMAND_LONG_DATA, HEARTBEAT_DATA, SET_POSITION_TARGET_LOCAL_NED_DATA,
    STATUSTEXT_DATA, VISION_POSITION_ESTIMATE_DATA,
};
use mavlink::MavHeader;
use orthonav::autopilot_input::AutopilotInput;
use orthonav::control::Command;
use orthonav::flight::{FlightCommand, PX4_MAIN_MODE_OFFBOARD};
use orthonav::localizer::{Attitude, Estimate};
use std::io;
use std::time::{Duration, Instant};

/// Between reopen attempts of a lost link.
const REOPEN_PERIOD: Duration = Duration::from_millis(200);

/// Our identity: system 1 (the vehicle), MAV_COMP_ID_ONBOARD_COMPUTER.
const OWN_SYSID: u32 = 1;
const OWN_COMPID: u8 = 191;
/// The autopilot we talk to.
const TARGET_SYSID: u8 = 1;
const TARGET_COMPID: u8 = 1;
/// Acceleration x/y, velocity z, yaw (CONTRACT.md): ignore x, y, z, vx, vy, az, yaw rate.
const TYPE_MASK_ACCEL_XY_VEL_Z_YAW: u16 = 2335;

pub struct Autopilot {
    port: Option<Port>,
    path: String,
    baud: u32,
    reopen_at: Instant,
    sequence: u8,
    /// What the autopilot has said so far.
    pub input: AutopilotInput,
    /// Messages of the current frame, written together so that a lockstep harness that wakes on
    /// the VISION_POSITION_ESTIMATE finds the setpoint with it.
    frame: Vec<u8>,
}

impl Autopilot {
    pub fn new(port: Port, path: &str, baud: u32) -> Autopilot {
        Autopilot {
            port: Some(port),
            path: path.to_string(),
            baud,
            reopen_at: Instant::now(),
            sequence: 0,
            input: AutopilotInput::default(),
            frame: Vec::new(),
        }
    }

    pub fn fd(&self) -> Option<i32> {
        self.port.as_ref().map(Port::fd)
    }

    pub fn wants_write(&self) -> bool {
        self.port.as_ref().is_some_and(Port::wants_write)
    }

    /// Reopen a lost link when it is time.
    pub fn tick(&mut self, now: Instant) {
        if self.port.is_some() || now < self.reopen_at {
            return;
        }
        match Port::open(&self.path, self.baud) {
            Ok(p) => {
                note!("autopilot: link {} reopened", self.path);
                self.port = Some(p);
                // Partial frames of the old connection mean nothing now.
                self.input.restart_framing();
            }
            Err(_) => self.reopen_at = now + REOPEN_PERIOD,
        }
    }

    /// The link hung up or failed: drop it and reopen later.
    pub fn lost(&mut self, why: &str) {
        if self.port.take().is_some() {
            note!("autopilot: link {} lost ({why}): reopening", self.path);
        }
        self.reopen_at = Instant::now() + REOPEN_PERIOD;
    }

    pub fn flush(&mut self) -> io::Result<()> {
        if let Some(Err(e)) = self.port.as_mut().map(Port::flush) {
            self.lost(&e.to_string());
        }
        Ok(())
    }

    /// Read and handle every complete message already waiting on the link.
    pub fn drain(&mut self) -> io::Result<()> {
        let mut buf = Vec::new();
        let result = match self.port.as_mut() {
            Some(p) => p.read_available(&mut buf),
            None => return Ok(()),
        };
        let mut notes = Vec::new();
        self.input.push(&buf, &mut notes);
        for n in notes {
            note!("{n}");
        }
        if let Err(e) = result {
            self.lost(&e.to_string());
        }
        Ok(())
    }

    fn send(&mut self, msg: &MavMessage) -> io::Result<()> {
        let header = MavHeader {
            system_id: OWN_SYSID,
            component_id: OWN_COMPID,
            sequence: self.sequence,
        };
        self.sequence = self.sequence.wrapping_add(1);
        let mut bytes = Vec::with_capacity(280);
        mavlink::write_v2_msg(&mut bytes, header, msg)
            .map_err(|e| io::Error::other(e.to_string()))?;
        self.frame.extend_from_slice(&bytes);
        Ok(())
    }

    /// Write the messages queued since the previous call in one go.
    pub fn end_frame(&mut self) -> io::Result<()> {
        let frame = std::mem::take(&mut self.frame);
        if let Some(Err(e)) = self.port.as_mut().map(|p| p.send(&frame)) {
            self.lost(&e.to_string());
        }
        Ok(())
    }

    /// HEARTBEAT as an onboard controller.
    pub fn send_heartbeat(&mut self) -> io::Result<()> {
        self.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }))
    }

    /// The pose of a frame, map frame converted NED-style; `usec` from the scan timestamp.
    pub fn send_vision(&mut self, t: f64, e: &Estimate, att: Option<Attitude>) -> io::Result<()> {
        let att = att.unwrap_or_default();
        self.send(&MavMessage::VISION_POSITION_ESTIMATE(
            VISION_POSITION_ESTIMATE_DATA {
                usec: (t * 1e6).round().max(0.0) as u64,
                x: e.x as f32,
                y: -e.y as f32,
                z: -e.z as f32,
                roll: att.roll as f32,
                pitch: att.pitch as f32,
                yaw: -e.yaw as f32,
            },
        ))
    }

    /// The setpoint: acceleration x/y, vertical velocity and yaw, converted to NED.
    pub fn send_setpoint(&mut self, t: f64, c: &Command) -> io::Result<()> {
        self.send(&MavMessage::SET_POSITION_TARGET_LOCAL_NED(
            SET_POSITION_TARGET_LOCAL_NED_DATA {
                time_boot_ms: (t * 1000.0).round().max(0.0) as u32,
                x: 0.0,
                y: 0.0,
                z: 0.0,
                vx: 0.0,
                vy: 0.0,
                vz: -c.vz as f32,
                afx: c.ax as f32,
                afy: -c.ay as f32,
                afz: 0.0,
                yaw: -c.yaw as f32,
                yaw_rate: 0.0,
                type_mask: PositionTargetTypemask::from_bits_truncate(TYPE_MASK_ACCEL_XY_VEL_Z_YAW),
                target_system: TARGET_SYSID,
                target_component: TARGET_COMPID,
                coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            },
        ))
    }

    /// A mission command as COMMAND_LONG; `attempt` (1 first) goes in `confirmation`.
    pub fn send_command(&mut self, cmd: FlightCommand, attempt: u8) -> io::Result<()> {
        let (command, p1, p2) = match cmd {
            // base mode MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4 main mode OFFBOARD.
            FlightCommand::SetOffboard => (
                MavCmd::MAV_CMD_DO_SET_MODE,
                1.0,
                f32::from(PX4_MAIN_MODE_OFFBOARD),
            ),
            FlightCommand::Arm => (MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0),
            FlightCommand::Disarm => (MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 0.0),
            FlightCommand::Land => (MavCmd::MAV_CMD_NAV_LAND, 0.0, 0.0),
        };
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p1,
            param2: p2,
            param3: 0.0,
            param4: 0.0,
            param5: 0.0,
            param6: 0.0,
            param7: 0.0,
            command,
            target_system: TARGET_SYSID,
            target_component: TARGET_COMPID,
            confirmation: attempt.saturating_sub(1),
        }))
    }

    /// A STATUSTEXT of our own (failures), at most 50 characters.
    pub fn send_statustext(&mut self, text: &str) -> io::Result<()> {
        let t: String = text.chars().filter(char::is_ascii).take(50).collect();
        self.send(&MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity: MavSeverity::MAV_SEVERITY_WARNING,
            text: t.as_str().into(),
        }))
    }
}

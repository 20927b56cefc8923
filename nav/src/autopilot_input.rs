//! The autopilot's messages as the navigator reads them (docs/MAVLINK.md sections 1, 4): MAVLink 2
//! bytes in, in chunks of any size, the newest status, attitude and boot time out. Pure (no
//! I/O) so every byte sequence can be fed to it in tests; lines worth logging come back as text.

use crate::flight::{Ack, AutopilotStatus, LandedState, PX4_MAIN_MODE_OFFBOARD};
use crate::localizer::Attitude;
use mavlink::dialects::common::{
    MavAutopilot, MavLandedState, MavMessage, MavModeFlag, MavSysStatusSensor, ATTITUDE_DATA,
    SYS_STATUS_DATA,
};
use mavlink::{MavHeader, MavlinkReader};
use std::collections::VecDeque;
use std::io::{self, Read};

/// The autopilot we listen to.
const TARGET_COMPID: u8 = 1;

/// Bytes read from the port, handed to the MAVLink reader, which keeps partial frames between
/// calls; "would block" when empty ends one drain.
#[derive(Default)]
struct Inbox(VecDeque<u8>);

impl Read for Inbox {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.0.is_empty() {
            return Err(io::ErrorKind::WouldBlock.into());
        }
        let n = buf.len().min(self.0.len());
        for (dst, src) in buf.iter_mut().zip(self.0.drain(..n)) {
            *dst = src;
        }
        Ok(n)
    }
}

/// What the autopilot has said so far.
pub struct AutopilotInput {
    reader: MavlinkReader<Inbox>,
    /// Newest HEARTBEAT, EXTENDED_SYS_STATE and the acks since the last `take_acks`.
    pub status: AutopilotStatus,
    /// Newest attitude (roll, pitch from ATTITUDE, yaw rate from HIGHRES_IMU when present).
    pub attitude: Option<Attitude>,
    /// Newest autopilot boot time seen (ATTITUDE), seconds: a clock for when scans stop.
    pub boot_time_s: Option<f64>,
    /// Newest heading of the autopilot's own attitude estimate (ATTITUDE yaw, NED: clockwise),
    /// radians, in the frame of the vision poses it fuses.
    pub yaw_ned: Option<f64>,
    /// An ATTITUDE arrived since `take_fresh_boot_time` was last called.
    boot_time_fresh: bool,
    /// Every attitude since `take_attitude_log`, with its boot time in seconds (oldest first,
    /// at most `ATTITUDE_LOG_MAX`): what dead reckoning through a scanner gap integrates.
    attitude_log: VecDeque<(f64, Attitude)>,
    highres_gyro_z: Option<f64>,
    /// What SYS_STATUS said of the 3-D gyro: None before the first one.
    gyro: Option<GyroStatus>,
    last_mode: Option<(u8, bool)>,
}

/// The 3-D gyro as SYS_STATUS reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GyroStatus {
    /// Present, enabled and healthy: its rates are measurements.
    Healthy,
    /// Absent, disabled or unhealthy: whatever rate the autopilot sends is no measurement.
    Unusable,
}

/// Attitude samples kept between two takes: ten seconds of ATTITUDE at 100 Hz.
const ATTITUDE_LOG_MAX: usize = 1000;

/// MAV_SYS_STATUS_SENSOR_3D_GYRO.
const SENSOR_3D_GYRO: u32 = 1;
/// HIGHRES_IMU fields_updated: xgyro, ygyro, zgyro; zgyro alone is bit value 32.
const HIGHRES_ZGYRO: u16 = 32;

impl Default for AutopilotInput {
    fn default() -> Self {
        AutopilotInput {
            reader: MavlinkReader::new(Inbox::default()),
            status: AutopilotStatus::default(),
            attitude: None,
            boot_time_s: None,
            yaw_ned: None,
            boot_time_fresh: false,
            attitude_log: VecDeque::new(),
            highres_gyro_z: None,
            gyro: None,
            last_mode: None,
        }
    }
}

impl AutopilotInput {
    /// SYS_STATUS: a gyro the autopilot does not list as present, enabled and healthy gives no
    /// rate, whatever ATTITUDE's yawspeed says (a bench without a gyro may send zeros there).
    fn sys_status(&mut self, s: &SYS_STATUS_DATA) {
        let bit = |v: MavSysStatusSensor| v.bits() & SENSOR_3D_GYRO != 0;
        let healthy = bit(s.onboard_control_sensors_present)
            && bit(s.onboard_control_sensors_enabled)
            && bit(s.onboard_control_sensors_health);
        self.gyro = Some(if healthy {
            GyroStatus::Healthy
        } else {
            GyroStatus::Unusable
        });
        if !healthy {
            self.highres_gyro_z = None;
            if let Some(att) = self.attitude.as_mut() {
                att.yaw_rate = None;
            }
        }
    }

    /// Forget partial frames: those of a connection that was lost mean nothing now.
    pub fn restart_framing(&mut self) {
        self.reader = MavlinkReader::new(Inbox::default());
    }

    /// Take bytes from the link and handle every message they complete.
    pub fn push(&mut self, bytes: &[u8], notes: &mut Vec<String>) {
        self.reader.get_mut().0.extend(bytes);
        loop {
            match self.reader.read_any_message::<MavMessage>() {
                Ok((header, msg)) => self.handle(header, msg, notes),
                Err(mavlink::error::MessageReadError::Io(e))
                    if e.kind() == io::ErrorKind::WouldBlock =>
                {
                    break
                }
                // A frame of an unknown message or with a bad enum: skip it.
                Err(_) => continue,
            }
        }
    }

    /// The boot time if an ATTITUDE brought it since the previous call: a boot time that did
    /// not move (the link is down) must not be paired with a new scan time.
    pub fn take_fresh_boot_time(&mut self) -> Option<f64> {
        let fresh = std::mem::take(&mut self.boot_time_fresh);
        self.boot_time_s.filter(|_| fresh)
    }

    /// The attitudes received since the previous call, with their boot times (seconds).
    pub fn take_attitude_log(&mut self) -> Vec<(f64, Attitude)> {
        self.attitude_log.drain(..).collect()
    }

    /// What SYS_STATUS said of the gyro (None before the first SYS_STATUS).
    pub fn gyro_status(&self) -> Option<GyroStatus> {
        self.gyro
    }

    /// A yaw rate that is a measurement: finite, and not from a gyro SYS_STATUS says is
    /// absent, disabled or unhealthy. None is "unknown", never "not turning".
    fn measured_rate(&self, rate: f64) -> Option<f64> {
        (rate.is_finite() && self.gyro != Some(GyroStatus::Unusable)).then_some(rate)
    }

    /// The acks received since the previous call.
    pub fn take_acks(&mut self) -> Vec<Ack> {
        std::mem::take(&mut self.status.acks)
    }

    /// ATTITUDE: the boot clock, roll and pitch, the yaw rate (HIGHRES_IMU's when there is
    /// one), the autopilot's heading, and the log dead reckoning integrates.
    fn attitude_message(&mut self, a: &ATTITUDE_DATA) {
        self.boot_time_s = Some(f64::from(a.time_boot_ms) / 1000.0);
        self.boot_time_fresh = true;
        let yaw_rate = self
            .highres_gyro_z
            .or_else(|| self.measured_rate(f64::from(a.yawspeed)));
        let att = Attitude {
            roll: f64::from(a.roll),
            pitch: f64::from(a.pitch),
            yaw_rate,
        };
        self.attitude = Some(att);
        self.yaw_ned = Some(f64::from(a.yaw)).filter(|y| y.is_finite());
        if self.attitude_log.len() >= ATTITUDE_LOG_MAX {
            self.attitude_log.pop_front();
        }
        self.attitude_log
            .push_back((f64::from(a.time_boot_ms) / 1000.0, att));
    }

    /// One decoded message: the newest HEARTBEAT of the autopilot, ATTITUDE, HIGHRES_IMU's
    /// gyro, EXTENDED_SYS_STATE, COMMAND_ACK; STATUSTEXT and mode changes go to `notes`.
    pub fn handle(&mut self, header: MavHeader, msg: MavMessage, notes: &mut Vec<String>) {
        match msg {
            MavMessage::HEARTBEAT(hb) => {
                // Only the autopilot's own heartbeat carries its mode (a ground station's or a
                // camera's would not).
                if header.component_id != TARGET_COMPID
                    || hb.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID
                {
                    return;
                }
                self.status.heartbeat_seen = true;
                self.status.armed = hb
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                self.status.main_mode = ((hb.custom_mode >> 16) & 0xff) as u8;
                let now = (self.status.main_mode, self.status.armed);
                if self.last_mode != Some(now) {
                    notes.push(format!(
                        "autopilot: main mode {}{}, {}",
                        now.0,
                        if now.0 == PX4_MAIN_MODE_OFFBOARD {
                            " (OFFBOARD)"
                        } else {
                            ""
                        },
                        if now.1 { "armed" } else { "disarmed" }
                    ));
                    self.last_mode = Some(now);
                }
            }
            MavMessage::ATTITUDE(a) => self.attitude_message(&a),
            // Only a fresh zgyro (bit value 32 of fields_updated) is a rate; a NaN one is none.
            MavMessage::HIGHRES_IMU(imu) if imu.fields_updated.bits() & HIGHRES_ZGYRO != 0 => {
                self.highres_gyro_z = self.measured_rate(f64::from(imu.zgyro));
                if let Some(att) = self.attitude.as_mut() {
                    att.yaw_rate = self.highres_gyro_z;
                }
            }
            MavMessage::SYS_STATUS(s) => self.sys_status(&s),
            MavMessage::EXTENDED_SYS_STATE(s) => {
                self.status.landed = match s.landed_state {
                    MavLandedState::MAV_LANDED_STATE_ON_GROUND => LandedState::OnGround,
                    MavLandedState::MAV_LANDED_STATE_IN_AIR => LandedState::InAir,
                    MavLandedState::MAV_LANDED_STATE_TAKEOFF => LandedState::Takeoff,
                    MavLandedState::MAV_LANDED_STATE_LANDING => LandedState::Landing,
                    _ => LandedState::Unknown,
                };
            }
            MavMessage::COMMAND_ACK(ack) => {
                self.status.acks.push(Ack {
                    command: ack.command as u32 as u16,
                    result: ack.result as u32 as u8,
                });
            }
            MavMessage::STATUSTEXT(t) => {
                let text = String::from_utf8_lossy(&t.text[..])
                    .trim_end_matches('\0')
                    .to_string();
                notes.push(format!("autopilot says: {text}"));
            }
            _ => {}
        }
    }
}

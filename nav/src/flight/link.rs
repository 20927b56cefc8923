//! What the sequencer hears from the autopilot (heartbeat, landed state, acks) and the
//! commands it asks of it, with their MAVLink numbers.

/// MAVLink command ids used here (MAV_CMD).
pub const MAV_CMD_DO_SET_MODE: u16 = 176;
pub const MAV_CMD_COMPONENT_ARM_DISARM: u16 = 400;
pub const MAV_CMD_NAV_LAND: u16 = 21;
/// PX4 main mode OFFBOARD in `(custom_mode >> 16) & 0xff` (docs/MAVLINK.md section 1).
pub const PX4_MAIN_MODE_OFFBOARD: u8 = 6;
/// MAV_RESULT_ACCEPTED.
pub const MAV_RESULT_ACCEPTED: u8 = 0;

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

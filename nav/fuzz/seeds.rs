//! Writes the seed corpus (`fuzz/corpus/<target>/`): real, valid inputs of every parser. Run
//! once by `fuzz_parsers seed`; the files are kept in the tree.

use mavlink::dialects::common::{
    MavAutopilot, MavCmd, MavLandedState, MavMessage, MavModeFlag, MavResult, MavSeverity,
    MavState, MavType, MavVtolState, ATTITUDE_DATA, COMMAND_ACK_DATA, EXTENDED_SYS_STATE_DATA,
    HEARTBEAT_DATA, HIGHRES_IMU_DATA, STATUSTEXT_DATA,
};
use mavlink::MavHeader;
use orthonav::config::Config;
use orthonav::scan::synth::{Pose, World};
use orthonav::scan::ScanGeometry;
use orthonav::scip::{checksum, encode_data_message, Encoding};
use std::path::Path;

/// A reply of text lines, each payload line with its sum after `;` (PP/VV/II style).
fn text_reply(echo: &str, status: &str, fields: &[&str]) -> Vec<u8> {
    let mut out = format!("{echo}\n{status}").into_bytes();
    out.push(checksum(status.as_bytes()));
    out.push(b'\n');
    for f in fields {
        out.extend_from_slice(f.as_bytes());
        out.push(b';');
        out.push(checksum(f.as_bytes()));
        out.push(b'\n');
    }
    out.push(b'\n');
    out
}

/// Named seed files of one target.
type Seeds = Vec<(&'static str, Vec<u8>)>;

fn scip_seeds() -> Seeds {
    let g = ScanGeometry::utm30lx();
    let c = Config::default();
    let pose = Pose {
        x: 2.0,
        y: 3.0,
        z: 1.0,
        yaw: 0.3,
        ..Pose::default()
    };
    let scan = World::office().scan(&g, &c.horizontal_mount, &pose, 0.0, 0.03, 7);
    let md = encode_data_message(
        "MD0000108001000",
        "99",
        123_456,
        &scan.ranges_mm,
        Encoding::Distance3,
    );
    let gd = encode_data_message(
        "GD0000108001",
        "00",
        654_321,
        &scan.ranges_mm,
        Encoding::Distance3,
    );
    let ms: Vec<u32> = scan.ranges_mm.iter().map(|&v| v.min(4095)).collect();
    let ms = encode_data_message("MS0000108003000", "99", 42, &ms[..361], Encoding::Distance2);
    let pp = text_reply(
        "PP",
        "00",
        &[
            "MODL:UTM-30LX(Hokuyo Automatic Co.,Ltd.)",
            "DMIN:23",
            "DMAX:60000",
            "ARES:1440",
            "AMIN:0",
            "AMAX:1080",
            "AFRT:540",
            "SCAN:2400",
        ],
    );
    let vv = text_reply(
        "VV",
        "00",
        &[
            "VEND:Hokuyo Automatic Co.,Ltd.",
            "PROD:SOKUIKI Sensor TOP-URG UTM-30LX",
            "FIRM:1.1.5(15/Nov./2011)",
            "PROT:SCIP 2.0",
            "SERI:11070120",
        ],
    );
    let ii = text_reply(
        "II",
        "00",
        &[
            "MODL:UTM-30LX",
            "LASR:ON",
            "SCSP:2400",
            "MESM:Measuring by Normal Mode",
            "SBPS:Full Speed USB",
            "TIME:00F1A2",
            "STAT:Sensor works well.",
        ],
    );
    let md_ack = b"MD0000108001000\n00P\n\n".to_vec();
    let qt = b"QT\n00P\n\n".to_vec();
    vec![
        ("md_utm30lx", md),
        ("gd_utm30lx", gd),
        ("ms_two_char", ms),
        ("pp_utm30lx", pp),
        ("vv_utm30lx", vv),
        ("ii_utm30lx", ii),
        ("md_ack", md_ack),
        ("qt", qt),
    ]
}

fn frame(component_id: u8, sequence: u8, msg: &MavMessage) -> Vec<u8> {
    let header = MavHeader {
        system_id: 1,
        component_id,
        sequence,
    };
    let mut out = Vec::new();
    mavlink::write_v2_msg(&mut out, header, msg).expect("encodes");
    out
}

fn mavlink_seeds() -> Seeds {
    let heartbeat = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 6 << 16,
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
            | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    });
    let attitude = MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: 12_345,
        roll: 0.02,
        pitch: -0.03,
        yaw: 1.2,
        rollspeed: 0.001,
        pitchspeed: -0.002,
        yawspeed: 0.1,
    });
    let imu = MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
        time_usec: 12_345_000,
        zgyro: 0.09,
        fields_updated: mavlink::dialects::common::HighresImuUpdatedFlags::from_bits_truncate(
            0xffff,
        ),
        ..HIGHRES_IMU_DATA::default()
    });
    let ess = MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
        vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
        landed_state: MavLandedState::MAV_LANDED_STATE_IN_AIR,
    });
    let ack = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        result: MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
    });
    let mut text = [0u8; 50];
    let said = b"Failsafe: offboard lost";
    text[..said.len()].copy_from_slice(said);
    let statustext = MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity: MavSeverity::MAV_SEVERITY_WARNING,
        text: text.into(),
    });
    let all = [&heartbeat, &attitude, &imu, &ess, &ack, &statustext];
    let mut stream = Vec::new();
    for (i, m) in all.iter().enumerate() {
        stream.extend(frame(1, i as u8, m));
    }
    vec![
        ("heartbeat_px4_offboard_armed", frame(1, 0, &heartbeat)),
        ("attitude", frame(1, 1, &attitude)),
        ("highres_imu", frame(1, 2, &imu)),
        ("extended_sys_state", frame(1, 3, &ess)),
        ("command_ack_rejected", frame(1, 4, &ack)),
        ("statustext", frame(1, 5, &statustext)),
        ("heartbeat_ground_station", frame(190, 6, &heartbeat)),
        ("stream_of_all", stream),
    ]
}

const MISSION: &str = "\
# A loop through the office, map frame, metres and degrees.
takeoff_height_m = 1.0
climb_speed_mps = 0.5
land_speed_mps = 0.3

[[waypoint]]
x = 6.0
y = 2.0
z = 1.0
yaw_deg = 0.0
speed_mps = 0.6

[[waypoint]]
x = 6.0
y = 5.0
z = 1.2
yaw_deg = 90.0
speed_mps = 0.6
hold_s = 2.0

[[waypoint]]
x = 2.0
y = 5.0
z = 1.0
yaw_deg = 180.0
speed_mps = 0.4
";

const CONFIG: &str = "\
# Overrides of the paper's defaults for a 45 degree hall.
alpha_deg = 45.0
translation_mode = \"both\"
heading_weight = \"information\"
keyframes = true
deskew = true
split_threshold_m = 0.1
point_gate_m = 0.35
keyframe_max_distance_m = 0.6

[horizontal_mount]
position_m = [0.0, 0.0, 0.1]
rpy_deg = [0.0, 0.0, 0.0]

[vertical_mount]
position_m = [0.0, 0.0, 0.05]
rpy_deg = [90.0, 90.0, 0.0]
";

/// Write every seed file.
pub fn write_all(corpus: &Path) -> std::io::Result<()> {
    let scip = scip_seeds();
    let sets: [(&str, Seeds); 5] = [
        ("scip_reply", scip.clone()),
        ("scip_stream", scip),
        ("mavlink", mavlink_seeds()),
        (
            "mission",
            vec![("office_loop.toml", MISSION.as_bytes().to_vec())],
        ),
        ("config", vec![("hall45.toml", CONFIG.as_bytes().to_vec())]),
    ];
    for (target, seeds) in sets {
        let dir = corpus.join(target);
        std::fs::create_dir_all(&dir)?;
        for (name, bytes) in seeds {
            std::fs::write(dir.join(name), bytes)?;
        }
    }
    Ok(())
}

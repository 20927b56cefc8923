//! The command line: a bad argument or file is one line on stderr naming it, exit status 2.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_orthonav"))
}

/// A file path in a directory of its own, removed when the returned guard drops.
fn scratch(name: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::Builder::new()
        .prefix("orthonav-cli-")
        .tempdir()
        .expect("a temp dir");
    let path = dir.path().join(name);
    (dir, path)
}

const MISSION: &str = "takeoff_height_m = 1.0\nclimb_speed_mps = 0.5\nland_speed_mps = 0.3\n\
[[waypoint]]\nx = 1.0\ny = 0.0\nz = 1.0\nyaw_deg = 0.0\nspeed_mps = 0.5\nhold_s = 1.0\n";

/// Run with the given arguments; returns (status, stderr).
fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = bin().args(args).output().expect("the binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const SERIAL_NULL: &str = "serial:/dev/null:921600";

/// A run's arguments: the horizontal scanner, the autopilot link and the mission given, the
/// vertical scanner on /dev/null, then `extra`.
fn devices<'a>(
    lidar_h: &'a str,
    mavlink: &'a str,
    mission: &'a str,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let mut args = vec![
        "--lidar-h",
        lidar_h,
        "--lidar-v",
        "/dev/null",
        "--mavlink",
        mavlink,
        "--mission",
        mission,
    ];
    args.extend_from_slice(extra);
    args
}

fn assert_one_line_naming(stderr: &str, needle: &str) {
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "stderr: {stderr:?}");
    assert!(lines[0].contains(needle), "{needle:?} not in {stderr:?}");
}

#[test]
fn unknown_argument_exits_2_naming_it() {
    let (code, err) = run(&["--lidar-h", "/dev/null", "--bogus-flag", "3"]);
    assert_eq!(code, Some(2));
    assert_one_line_naming(&err, "--bogus-flag");
}

#[test]
fn bad_rate_exits_2_naming_it() {
    let (_dir, mission) = scratch("rate.toml");
    std::fs::write(&mission, MISSION).unwrap();
    let m = mission.to_str().unwrap();
    let (code, err) = run(&devices("/dev/null", SERIAL_NULL, m, &["--rate", "25"]));
    assert_eq!(code, Some(2));
    assert_one_line_naming(&err, "--rate");
}

#[test]
fn missing_mission_file_exits_2_naming_it() {
    let (code, err) = run(&devices(
        "/dev/null",
        SERIAL_NULL,
        "/nonexistent/mission.toml",
        &[],
    ));
    assert_eq!(code, Some(2));
    assert_one_line_naming(&err, "/nonexistent/mission.toml");
}

#[test]
fn bad_mission_key_exits_2_naming_it() {
    let (_dir, mission) = scratch("bad.toml");
    std::fs::write(&mission, MISSION.replace("hold_s", "hold_time")).unwrap();
    let m = mission.to_str().unwrap();
    let (code, err) = run(&devices("/dev/null", SERIAL_NULL, m, &[]));
    assert_eq!(code, Some(2));
    assert_one_line_naming(&err, "hold_time");
}

#[test]
fn bad_link_and_missing_device_exit_2() {
    let (_dir, mission) = scratch("ok.toml");
    std::fs::write(&mission, MISSION).unwrap();
    let m = mission.to_str().unwrap();
    let (code, err) = run(&devices("/dev/null", "udp:127.0.0.1", m, &[]));
    assert_eq!(code, Some(2));
    assert_one_line_naming(&err, "--mavlink");
    let (code, err) = run(&devices("/nonexistent/ttyACM0", SERIAL_NULL, m, &[]));
    assert_eq!(code, Some(2));
    assert_one_line_naming(&err, "/nonexistent/ttyACM0");
}

#[test]
fn missing_required_argument_exits_2() {
    let (code, err) = run(&["--lidar-h", "/dev/null"]);
    assert_eq!(code, Some(2));
    assert_one_line_naming(&err, "--lidar-v");
}

//! End to end on ptys, in lockstep: fake scanners answer the handshake, then one horizontal scan
//! at a time is written (with the attitude and vertical scans older than it first) and the test
//! waits for the navigator's VISION_POSITION_ESTIMATE before the next. Two runs fed the same
//! bytes must write the same bytes (MAVLink and trajectory).

use mavlink::dialects::common::{
    MavAutopilot, MavCmd, MavLandedState, MavMessage, MavModeFlag, MavResult, MavState, MavType,
    ATTITUDE_DATA, COMMAND_ACK_DATA, EXTENDED_SYS_STATE_DATA, HEARTBEAT_DATA,
};
use mavlink::{MavHeader, MavlinkReader};
use orthonav::scip::{checksum, encode_data_message, Encoding};
use std::collections::VecDeque;
use std::io::Read;
use std::os::unix::io::RawFd;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

struct Pty {
    master: RawFd,
    slave_path: String,
    /// The test's own descriptor of the slave, or -1 (`open_pty_watched`).
    watch: RawFd,
}

fn open_pty() -> Pty {
    open_pty_watched(false)
}

/// A pty; with `watch`, the test keeps a descriptor of the slave to see what the navigator has
/// not read yet (`wait_consumed`), at the cost of never seeing the navigator hang up.
fn open_pty_watched(watch: bool) -> Pty {
    let (mut m, mut s) = (0, 0);
    // SAFETY: openpty writes two descriptors; no name, termios or winsize buffers are passed.
    let rc = unsafe {
        libc::openpty(
            &mut m,
            &mut s,
            std::ptr::null_mut(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert_eq!(rc, 0, "openpty");
    // SAFETY: termios of the slave we just opened; raw so nothing is echoed or translated.
    unsafe {
        let mut t: libc::termios = std::mem::zeroed();
        libc::tcgetattr(s, &mut t);
        libc::cfmakeraw(&mut t);
        libc::tcsetattr(s, libc::TCSANOW, &t);
        let name = std::ffi::CStr::from_ptr(libc::ttyname(s))
            .to_string_lossy()
            .into_owned();
        // The navigator opens the slave itself; keeping our slave fd would hide its hang-up.
        let watch = if watch {
            s
        } else {
            libc::close(s);
            -1
        };
        libc::fcntl(
            m,
            libc::F_SETFL,
            libc::fcntl(m, libc::F_GETFL) | libc::O_NONBLOCK,
        );
        Pty {
            master: m,
            slave_path: name,
            watch,
        }
    }
}

/// Wait until the navigator has read everything written to `pty` (its slave's input queue is
/// empty): a frame's attitude and height must be in before its scan, or two runs of the same
/// inputs take them in different frames on a busy machine. Returns at once once the navigator
/// has exited (the mission's end), which leaves the rest unread.
fn wait_consumed(pty: &Pty, child: &mut std::process::Child) {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let mut pfd = libc::pollfd {
            fd: pty.watch,
            events: libc::POLLIN,
            revents: 0,
        };
        let mut unread: libc::c_int = 0;
        // SAFETY: a poll of one live descriptor, then FIONREAD into an int. n_tty's poll moves
        // what the master wrote into the slave's queue first, so the count includes it.
        unsafe {
            libc::poll(&mut pfd, 1, 0);
            libc::ioctl(pty.watch, libc::FIONREAD, &mut unread);
        }
        if unread == 0 || matches!(child.try_wait(), Ok(Some(_))) {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "the navigator left {unread} bytes unread on {}",
            pty.slave_path
        );
        std::thread::sleep(Duration::from_micros(200));
    }
}

fn write_all(fd: RawFd, mut bytes: &[u8]) {
    let deadline = Instant::now() + Duration::from_secs(5);
    while !bytes.is_empty() {
        // SAFETY: writing from a live slice.
        let n = unsafe { libc::write(fd, bytes.as_ptr().cast(), bytes.len()) };
        if n > 0 {
            bytes = &bytes[n as usize..];
        } else {
            assert!(Instant::now() < deadline, "write stalled");
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

fn read_some(fd: RawFd) -> Vec<u8> {
    let mut buf = [0u8; 8192];
    // SAFETY: reading into a stack buffer of its length.
    let n = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
    if n > 0 {
        buf[..n as usize].to_vec()
    } else {
        Vec::new()
    }
}

fn info_reply(cmd: &str, fields: &[&str]) -> Vec<u8> {
    let mut out = format!("{cmd}\n00P\n");
    for f in fields {
        out.push_str(&format!("{f};{}\n", checksum(f.as_bytes()) as char));
    }
    out.push('\n');
    out.into_bytes()
}

/// A scanner's side of the handshake: answers every complete command line; true once MD came.
fn serve(fd: RawFd, line: &mut Vec<u8>, pp: &[&str]) -> bool {
    let mut started = false;
    for b in read_some(fd) {
        if b != b'\n' {
            line.push(b);
            continue;
        }
        let cmd = String::from_utf8_lossy(line).into_owned();
        line.clear();
        let reply = match cmd.as_str() {
            "" => continue,
            "SCIP2.0" => b"SCIP2.0\n0\n\n".to_vec(),
            "QT" => b"QT\n00P\n\n".to_vec(),
            "PP" => info_reply("PP", pp),
            c if c.starts_with("MD") => {
                started = true;
                format!("{c}\n00P\n\n").into_bytes()
            }
            c => format!("{c}\n0Ee\n\n").into_bytes(),
        };
        write_all(fd, &reply);
    }
    started
}

const UTM_PP: [&str; 8] = [
    "MODL:UTM-30LX(Hokuyo Automatic Co.,Ltd.)",
    "DMIN:23",
    "DMAX:60000",
    "ARES:1440",
    "AMIN:0",
    "AMAX:1080",
    "AFRT:540",
    "SCAN:2400",
];
const URG_PP: [&str; 8] = [
    "MODL:URG-04LX(Hokuyo Automatic Co.,Ltd.)",
    "DMIN:20",
    "DMAX:5600",
    "ARES:1024",
    "AMIN:44",
    "AMAX:725",
    "AFRT:384",
    "SCAN:600",
];

/// Ranges in mm from (x, y, yaw) to the walls of a room x in [-3, 5], y in [-2, 4].
fn room_scan(x: f64, y: f64, yaw: f64) -> Vec<u32> {
    (0..=1080)
        .map(|i| {
            let a = yaw + (i as f64 - 540.0) * std::f64::consts::TAU / 1440.0;
            let (dx, dy) = (a.cos(), a.sin());
            let mut t = f64::INFINITY;
            for (d, p, lo, hi) in [(dx, x, -3.0, 5.0), (dy, y, -2.0, 4.0)] {
                if d.abs() > 1e-9 {
                    for wall in [lo, hi] {
                        let s = (wall - p) / d;
                        if s > 0.0 {
                            t = t.min(s);
                        }
                    }
                }
            }
            (t * 1000.0).round().min(60_000.0) as u32
        })
        .collect()
}

/// The vertical scanner (5 cm above the body origin) at height `z` over a flat floor
/// (theta = 0 straight down); beyond 5.6 m or near the horizon there is no return (0). The body
/// origin rests 3 cm above the floor on the landing gear (at exactly 0 the localizer reports no
/// floor).
fn floor_scan(z: f64) -> Vec<u32> {
    let z = z + 0.03;
    (44..=725)
        .map(|i| {
            let th = (i as f64 - 384.0) * std::f64::consts::TAU / 1024.0;
            let r = (z + 0.05) / th.cos();
            if th.abs() < 1.53 && r < 5.6 {
                (r * 1000.0).round() as u32
            } else {
                0
            }
        })
        .collect()
}

fn count_vpe(reader: &mut MavlinkReader<&[u8]>) -> usize {
    let mut n = 0;
    while let Ok((_, msg)) = reader.read_any_message::<MavMessage>() {
        if matches!(msg, MavMessage::VISION_POSITION_ESTIMATE(_)) {
            n += 1;
        }
    }
    n
}

/// orthonav on the scanners' and the autopilot's ptys with `mission` (TOML) written to a
/// directory of its own, its trajectory to `out.tum` there, then `extra`: (the directory,
/// removed when it drops at the end of the run whatever the outcome; the trajectory's path;
/// the child, stderr piped).
fn spawn_on(
    tag: &str,
    [h, v, mav]: [&Pty; 3],
    mission: &str,
    extra: &[&str],
) -> (tempfile::TempDir, PathBuf, std::process::Child) {
    let dir = tempfile::Builder::new()
        .prefix(&format!("orthonav-{tag}-"))
        .tempdir()
        .unwrap();
    let mission_path = dir.path().join("mission.toml");
    std::fs::write(&mission_path, mission).unwrap();
    let tum: PathBuf = dir.path().join("out.tum");
    let child = Command::new(env!("CARGO_BIN_EXE_orthonav"))
        .args(["--lidar-h", &h.slave_path, "--lidar-v", &v.slave_path])
        .arg("--mavlink")
        .arg(format!("serial:{}:921600", mav.slave_path))
        .arg("--mission")
        .arg(&mission_path)
        .arg("--trajectory-out")
        .arg(&tum)
        .args(extra)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    (dir, tum, child)
}

/// Answer both scanners' handshakes until both stream (10 s at most); what `mav` said
/// meanwhile, if it is watched.
fn handshake(h: &Pty, v: &Pty, mav: Option<&Pty>) -> Vec<u8> {
    let (mut lh, mut lv) = (Vec::new(), Vec::new());
    let (mut h_up, mut v_up) = (false, false);
    let mut out = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(10);
    while !(h_up && v_up) {
        assert!(Instant::now() < deadline, "handshake did not complete");
        h_up |= serve(h.master, &mut lh, &UTM_PP);
        v_up |= serve(v.master, &mut lv, &URG_PP);
        if let Some(m) = mav {
            out.extend(read_some(m.master));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    out
}

/// One lockstep run of `frames` horizontal scans; returns (MAVLink bytes out, trajectory).
fn run_once(tag: &str, frames: usize) -> (Vec<u8>, String) {
    let (h, v, mav) = (open_pty(), open_pty(), open_pty());
    let (_dir, tum, mut child) = spawn_on(
        &format!("replay-{tag}"),
        [&h, &v, &mav],
        "takeoff_height_m = 1.0\nclimb_speed_mps = 0.5\nland_speed_mps = 0.3\n[[waypoint]]\n\
         x = 1.0\ny = 0.0\nz = 1.0\nyaw_deg = 0.0\nspeed_mps = 0.5\nhold_s = 0.0\n",
        &["--localize-only"],
    );
    let mut out = handshake(&h, &v, Some(&mav));
    assert!(out.is_empty(), "nothing is sent before the first frame");

    let floor = floor_scan(1.0);
    let mut seq = 0u8;
    for k in 0..frames {
        let t_ms = 5000 + 25 * k as u32;
        let att = MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 1000 + 25 * k as u32,
            ..Default::default()
        });
        let mut bytes = Vec::new();
        let hdr = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: seq,
        };
        seq = seq.wrapping_add(1);
        mavlink::write_v2_msg(&mut bytes, hdr, &att).unwrap();
        write_all(mav.master, &bytes);
        if k % 4 == 0 {
            let echo = "MD0044072501000";
            let msg = encode_data_message(echo, "99", 9000 + t_ms, &floor, Encoding::Distance3);
            write_all(v.master, &msg);
        }
        let x = 0.3 * (k as f64 * 0.02).sin();
        let ranges = room_scan(x, 0.1 * x, 0.05 * x);
        let msg = encode_data_message("MD0000108001000", "99", t_ms, &ranges, Encoding::Distance3);
        write_all(h.master, &msg);
        // Lockstep: wait for this frame's VISION_POSITION_ESTIMATE.
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            out.extend(read_some(mav.master));
            let mut r = MavlinkReader::new(&out[..]);
            if count_vpe(&mut r) > k {
                break;
            }
            assert!(Instant::now() < deadline, "no estimate for frame {k}");
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut err);
    }
    let traj = std::fs::read_to_string(&tum).unwrap_or_default();
    for fd in [h.master, v.master, mav.master] {
        // SAFETY: closing descriptors this test opened.
        unsafe { libc::close(fd) };
    }
    assert!(err.contains("first frame"), "stderr: {err}");
    (out, traj)
}

/// The two tests each spawn navigators on ptys of this one process. A child spawned by one test
/// inherits the pty descriptors the other has open at that moment (they are not close-on-exec),
/// which keeps the other's devices from hanging up and breaks its handshake: run them one at a
/// time.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn same_bytes_in_give_same_bytes_out() {
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let frames = 120;
    let (out_a, traj_a) = run_once("a", frames);
    let (out_b, traj_b) = run_once("b", frames);
    assert_eq!(traj_a.lines().count(), frames);
    let first = traj_a.lines().next().unwrap_or_default();
    assert!(first.starts_with("5.000000 "), "{first}");
    assert_eq!(traj_a, traj_b);
    assert_eq!(out_a, out_b);
    // Heartbeats at 1 Hz of scan time: 120 frames of 25 ms = 3 s -> 3 heartbeats.
    let mut r = MavlinkReader::new(&out_a[..]);
    let mut hb = 0;
    while let Ok((h, m)) = r.read_any_message::<MavMessage>() {
        assert_eq!((h.system_id, h.component_id), (1, 191));
        if matches!(m, MavMessage::HEARTBEAT(_)) {
            hb += 1;
        }
    }
    assert_eq!(hb, 3);
}

/// Bytes from the navigator, parsed as they come (partial frames stay buffered).
#[derive(Default)]
struct Feed(VecDeque<u8>);

impl Read for Feed {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.0.is_empty() {
            return Err(std::io::ErrorKind::WouldBlock.into());
        }
        let n = buf.len().min(self.0.len());
        for (d, s) in buf.iter_mut().zip(self.0.drain(..n)) {
            *d = s;
        }
        Ok(n)
    }
}

/// A PX4 as small as the mission needs: OFFBOARD and arming on command, a vehicle that follows
/// the commanded vertical speed, landed state on the ground.
struct FakePx4 {
    armed: bool,
    offboard: bool,
    z: f64,
    vz: f64,
    seq: u8,
    commands: Vec<(u32, f32)>,
}

impl FakePx4 {
    fn msg(&mut self, m: &MavMessage) -> Vec<u8> {
        let mut b = Vec::new();
        let hdr = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        mavlink::write_v2_msg(&mut b, hdr, m).unwrap();
        b
    }

    fn heartbeat(&mut self) -> Vec<u8> {
        let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if self.armed {
            base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        let custom_mode = if self.offboard {
            6 << 16
        } else {
            (4 << 16) | (3 << 24)
        };
        self.msg(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: base,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }))
    }

    /// Handle what the navigator sent; returns the replies.
    fn handle(&mut self, m: MavMessage) -> Vec<u8> {
        match m {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp) => {
                self.vz = -f64::from(sp.vz);
                Vec::new()
            }
            MavMessage::COMMAND_LONG(c) => {
                self.commands.push((c.command as u32, c.param1));
                match c.command {
                    MavCmd::MAV_CMD_DO_SET_MODE => self.offboard = c.param2 == 6.0,
                    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => self.armed = c.param1 == 1.0,
                    _ => {}
                }
                let mut out = self.msg(&MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                    command: c.command,
                    result: MavResult::MAV_RESULT_ACCEPTED,
                }));
                // PX4 shows the new state in its next heartbeat; send it at once.
                out.extend(self.heartbeat());
                out
            }
            _ => Vec::new(),
        }
    }
}

/// What one lockstep mission produced.
struct Flown {
    status: Option<i32>,
    /// Every byte the navigator wrote on the MAVLink link.
    mavlink: Vec<u8>,
    trajectory: String,
    /// COMMAND_LONG (command id, param1) in the order received.
    commands: Vec<(u32, f32)>,
}

/// A whole mission in lockstep.
fn fly_once(tag: &str) -> Flown {
    let (h, v, mav) = (open_pty(), open_pty_watched(true), open_pty_watched(true));
    let (_dir, tum, mut child) = spawn_on(
        &format!("fly-{tag}"),
        [&h, &v, &mav],
        "takeoff_height_m = 1.0\nclimb_speed_mps = 0.5\nland_speed_mps = 0.5\n[[waypoint]]\n\
         x = 0.3\ny = 0.0\nz = 1.0\nyaw_deg = 0.0\nspeed_mps = 0.5\nhold_s = 0.0\n",
        &[],
    );
    handshake(&h, &v, None);
    let mut px4 = FakePx4 {
        armed: false,
        offboard: false,
        z: 0.0,
        vz: 0.0,
        seq: 0,
        commands: Vec::new(),
    };
    let mut out = Vec::new();
    let mut reader = MavlinkReader::new(Feed::default());
    let mut vpe = 0usize;
    let mut status = None;
    let ranges = room_scan(0.0, 0.0, 0.0);
    'frames: for k in 0..3000usize {
        let mut to_px4 = Vec::new();
        if k % 40 == 0 {
            to_px4.extend(px4.heartbeat());
            let landed = if px4.z <= 1e-3 {
                MavLandedState::MAV_LANDED_STATE_ON_GROUND
            } else {
                MavLandedState::MAV_LANDED_STATE_IN_AIR
            };
            to_px4.extend(
                px4.msg(&MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
                    landed_state: landed,
                    ..Default::default()
                })),
            );
        }
        to_px4.extend(px4.msg(&MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 1000 + 25 * k as u32,
            ..Default::default()
        })));
        write_all(mav.master, &to_px4);
        wait_consumed(&mav, &mut child);
        let t_ms = 5000 + 25 * k as u32;
        if k % 4 == 0 {
            let msg = encode_data_message(
                "MD0044072501000",
                "99",
                9000 + t_ms,
                &floor_scan(px4.z),
                Encoding::Distance3,
            );
            write_all(v.master, &msg);
            wait_consumed(&v, &mut child);
        }
        let msg = encode_data_message("MD0000108001000", "99", t_ms, &ranges, Encoding::Distance3);
        write_all(h.master, &msg);
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            let bytes = read_some(mav.master);
            out.extend_from_slice(&bytes);
            reader.get_mut().0.extend(bytes);
            let mut replies = Vec::new();
            while let Ok((_, m)) = reader.read_any_message::<MavMessage>() {
                if matches!(m, MavMessage::VISION_POSITION_ESTIMATE(_)) {
                    vpe += 1;
                }
                replies.extend(px4.handle(m));
            }
            write_all(mav.master, &replies);
            if vpe > k {
                break;
            }
            if let Ok(Some(s)) = child.try_wait() {
                status = s.code();
                break 'frames;
            }
            assert!(Instant::now() < deadline, "no estimate for frame {k}");
            std::thread::sleep(Duration::from_millis(1));
        }
        if px4.armed {
            px4.z = (px4.z + px4.vz * 0.025).max(0.0);
        }
    }
    if status.is_none() {
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Ok(Some(s)) = child.try_wait() {
                status = s.code();
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = child.kill();
        let _ = child.wait();
    }
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut err);
    }
    for fd in [h.master, v.master, mav.master, v.watch, mav.watch] {
        // SAFETY: closing descriptors this test opened.
        unsafe { libc::close(fd) };
    }
    assert_eq!(status, Some(0), "stderr:\n{err}");
    let traj = std::fs::read_to_string(&tum).unwrap_or_default();
    Flown {
        status,
        mavlink: out,
        trajectory: traj,
        commands: px4.commands,
    }
}

#[test]
fn a_mission_flies_lands_disarms_and_replays_identically() {
    let _serial = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let a = fly_once("a");
    let b = fly_once("b");
    assert_eq!(a.status, Some(0));
    // DO_SET_MODE (176) OFFBOARD, arm (400, 1), disarm (400, 0).
    assert_eq!(a.commands, vec![(176, 1.0), (400, 1.0), (400, 0.0)]);
    assert_eq!(a.commands, b.commands);
    assert_eq!(a.trajectory, b.trajectory);
    assert_eq!(a.mavlink, b.mavlink);
    // The climb shows in the trajectory: the vehicle went up to about the take-off height.
    let top = a
        .trajectory
        .lines()
        .filter_map(|l| l.split_whitespace().nth(3)?.parse::<f64>().ok())
        .fold(0.0f64, f64::max);
    assert!(top > 0.8 && top < 1.3, "highest z {top}");
}

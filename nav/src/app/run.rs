//! The main loop: one thread polls the two scanners and the autopilot.
//!
//! On each complete horizontal scan, first everything already readable on the MAVLink link is
//! handled (newest attitude, heartbeat, acks), then every complete vertical scan, then the
//! horizontal frame: localizer, flight step, HEARTBEAT when due, VISION_POSITION_ESTIMATE, the
//! setpoint and any command written together, a TUM line. Time is the horizontal scanner's
//! timestamps (and, while it is silent, the autopilot's boot clock mapped onto them), never the
//! wall clock, so two runs fed the same bytes write the same bytes. The wall clock only bounds
//! poll(2) and paces reconnection.

use super::autopilot::Autopilot;
use super::cli::Setup;
use super::lidar::Lidar;
use super::port::Port;
use super::timeline::Timeline;
use orthonav::control::Rpt;
use orthonav::flight::{Flight, FlightConfig, FlightOutput, MethodGuidance, Phase};
use orthonav::localizer::{Estimate, Localizer};
use orthonav::scan::Scan;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::time::{Duration, Instant};

/// poll(2) timeout: liveness only.
const POLL_MS: i32 = 50;
/// Silence of the horizontal scanner (autopilot clock) before flight steps run without it.
const SCAN_SILENCE_S: f64 = 0.25;
/// Vertical scanner periods without a scan after which the height counts as stale.
const VERTICAL_STALE_PERIODS: f64 = 5.0;
/// Period of those steps, seconds of autopilot time.
const BLIND_STEP_S: f64 = 0.1;

/// Exit status: 0 mission done (or localize-only ended), 1 failure while running, 2 bad setup.
pub fn run(setup: Setup) -> i32 {
    let Setup {
        args,
        link,
        mission,
        config,
    } = setup;
    let port = match Port::open(&link.path, link.baud) {
        Ok(p) => p,
        Err(e) => {
            note!("--mavlink {}: {e}", link.path);
            return 2;
        }
    };
    let mut autopilot = Autopilot::new(port, &link.path, link.baud);
    let mut tum = match &args.trajectory_out {
        Some(p) => match File::create(p) {
            Ok(f) => Some(BufWriter::new(f)),
            Err(e) => {
                note!("--trajectory-out {}: {e}", p.display());
                return 2;
            }
        },
        None => None,
    };
    let start = Instant::now();
    let mut lidar_h = Lidar::new(
        "lidar-h",
        &args.lidar_h.to_string_lossy(),
        Some(f64::from(args.rate)),
        start,
    );
    let mut lidar_v = Lidar::new("lidar-v", &args.lidar_v.to_string_lossy(), None, start);

    let flight_cfg = FlightConfig {
        a_max: config.reference_accel_mps2,
        ..FlightConfig::default()
    };
    let mut flight = (!args.localize_only).then(|| {
        Flight::new(
            flight_cfg,
            mission.clone(),
            MethodGuidance::new(Rpt::new(&config), config.reference_accel_mps2),
        )
    });
    note!(
        "orthonav: {} waypoint(s), alpha {} deg, {} Hz{}",
        mission.waypoints.len(),
        config.alpha_deg,
        args.rate,
        if args.localize_only {
            ", localize only"
        } else {
            ""
        }
    );

    let mut localizer: Option<Localizer> = None;
    let mut timeline_h: Option<Timeline> = None;
    let mut timeline_v: Option<Timeline> = None;
    let mut vertical_period = 0.1;
    let mut pending_v: Vec<Scan> = Vec::new();
    let mut next_heartbeat: Option<f64> = None;
    let mut boot_heartbeat: Option<f64> = None;
    // Horizontal-timeline time of the frame after the newest vertical scan.
    let mut vertical_at: Option<f64> = None;
    let mut last_scan_t: Option<f64> = None;
    // Scan time minus autopilot boot time at the last frame: maps the autopilot's clock onto
    // the scan timeline while the horizontal scanner is silent.
    let mut clock_offset: Option<f64> = None;
    let mut last_step_t: f64 = f64::NEG_INFINITY;
    let mut last_wait_note = start;
    let mut frames: u64 = 0;
    let mut cost = super::cost::FrameCost::new();

    super::stop::install();
    loop {
        if super::stop::requested() {
            // Ended from outside (SIGTERM or SIGINT): say what the flight cost, then go.
            note!("orthonav: {}", cost.summary());
            note!("orthonav: stopped by a signal after {frames} frames");
            return 0;
        }
        let now = Instant::now();
        lidar_h.tick(now, autopilot.boot_time_s);
        lidar_v.tick(now, autopilot.boot_time_s);
        autopilot.tick(now);

        let mut fds = Vec::with_capacity(3);
        let entries: [(Option<i32>, bool); 3] = [
            (autopilot.fd(), autopilot.wants_write()),
            (lidar_h.fd(), lidar_h.wants_write()),
            (lidar_v.fd(), lidar_v.wants_write()),
        ];
        let mut which = Vec::with_capacity(3);
        for (i, (fd, w)) in entries.iter().enumerate() {
            if let Some(fd) = fd {
                let mut events = libc::POLLIN;
                if *w {
                    events |= libc::POLLOUT;
                }
                fds.push(libc::pollfd {
                    fd: *fd,
                    events,
                    revents: 0,
                });
                which.push(i);
            }
        }
        // SAFETY: `fds` is a live array of pollfd of the given length.
        let n = unsafe { libc::poll(fds.as_mut_ptr(), fds.len() as libc::nfds_t, POLL_MS) };
        if n < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() != std::io::ErrorKind::Interrupted {
                note!("orthonav: poll failed: {e}");
                return 1;
            }
            continue;
        }
        let now = Instant::now();
        let mut revents = [0i16; 3];
        for (k, &i) in which.iter().enumerate() {
            revents[i] = fds[k].revents;
        }
        let gone = libc::POLLHUP | libc::POLLERR | libc::POLLNVAL;

        // Output first, so queued bytes leave before new ones are made.
        if revents[0] & libc::POLLOUT != 0 {
            if let Err(e) = autopilot.flush() {
                note!("--mavlink {}: write failed: {e}", link.path);
                return 1;
            }
        }
        if revents[1] & libc::POLLOUT != 0 {
            lidar_h.flush(now);
        }
        if revents[2] & libc::POLLOUT != 0 {
            lidar_v.flush(now);
        }

        let mut scans_h = Vec::new();
        if revents[1] & (libc::POLLIN | gone) != 0 {
            lidar_h.on_readable(now, &mut scans_h);
            // A hung-up tty also reports POLLIN (reads return end of file): hang-up wins once
            // the last bytes are read.
            if revents[1] & gone != 0 {
                lidar_h.hang_up(now);
            }
        }
        // A horizontal scan completes a frame: everything older on the other links first.
        if !scans_h.is_empty() || revents[0] & (libc::POLLIN | gone) != 0 {
            if let Err(e) = autopilot.drain() {
                note!("--mavlink {}: read failed: {e}", link.path);
                return 1;
            }
            if revents[0] & gone != 0 {
                autopilot.lost("hang-up");
            }
            // Before the first frame there is no scan time: HEARTBEAT follows the autopilot's
            // boot clock (message content, so still deterministic) to announce us meanwhile.
            if frames == 0 {
                if let Some(boot) = autopilot.boot_time_s {
                    heartbeat_if_due(&mut autopilot, &mut boot_heartbeat, boot);
                    if let Err(e) = autopilot.end_frame() {
                        note!("--mavlink {}: write failed: {e}", link.path);
                        return 1;
                    }
                }
            }
        }
        if !scans_h.is_empty() || revents[2] & (libc::POLLIN | gone) != 0 {
            lidar_v.on_readable(now, &mut pending_v);
            if revents[2] & gone != 0 {
                lidar_v.hang_up(now);
            }
        }

        if localizer.is_none() {
            if let (Some(h), Some(v)) = (lidar_h.geometry(), lidar_v.geometry()) {
                note!("orthonav: both scanners streaming: localizing");
                localizer = Some(Localizer::new(&config, h, v));
                timeline_h = Some(Timeline::new("lidar-h", h.scan_period_s));
                timeline_v = Some(Timeline::new("lidar-v", v.scan_period_s));
                vertical_period = v.scan_period_s;
            } else if now - last_wait_note > Duration::from_secs(5) {
                last_wait_note = now;
                note!(
                    "orthonav: waiting for the scanners (horizontal {}, vertical {})",
                    if lidar_h.streaming() { "up" } else { "down" },
                    if lidar_v.streaming() { "up" } else { "down" }
                );
            }
        }
        let (Some(loc), Some(tl_h), Some(tl_v)) =
            (localizer.as_mut(), timeline_h.as_mut(), timeline_v.as_mut())
        else {
            pending_v.clear();
            continue;
        };

        let mut outcome: Option<i32> = None;
        for mut scan in scans_h {
            let att = autopilot.attitude.unwrap_or_default();
            let mut fresh_vertical = false;
            for mut v in pending_v.drain(..) {
                if let Some(t) = tl_v.map(v.timestamp_s, lidar_v.epoch, autopilot.boot_time_s) {
                    v.timestamp_s = t;
                    loc.process_vertical(&v, att);
                    fresh_vertical = true;
                }
            }
            let Some(t) = tl_h.map(scan.timestamp_s, lidar_h.epoch, autopilot.boot_time_s) else {
                note!(
                    "lidar-h: scan time {:.3} s did not advance: frame skipped",
                    scan.timestamp_s
                );
                continue;
            };
            scan.timestamp_s = t;
            last_scan_t = Some(t);
            if fresh_vertical {
                vertical_at = Some(t);
            }
            let started = Instant::now();
            let mut est = loc.process_horizontal(&scan, att);
            cost.add(started.elapsed());
            // The localizer keeps the last height while the vertical scanner is silent (lost,
            // re-enumerating); beyond a few of its periods that height is stale, and the flight
            // must treat it so.
            let vertical_alive =
                vertical_at.is_some_and(|at| t - at <= VERTICAL_STALE_PERIODS * vertical_period);
            if !vertical_alive {
                est.height_ok = false;
            }
            if let Some(f) = flight.as_mut() {
                f.set_vertical_alive(vertical_alive);
            }
            frames += 1;
            if let Some(boot) = autopilot.take_fresh_boot_time() {
                clock_offset = Some(t - boot);
            }
            if frames == 1 && boot_heartbeat.is_some() {
                // One was just sent on the boot clock: continue the 1 Hz from here.
                next_heartbeat = Some(t + 1.0);
            }
            heartbeat_if_due(&mut autopilot, &mut next_heartbeat, t);
            let send = autopilot.send_vision(t, &est, autopilot.attitude);
            let step = flight.as_mut().map(|f| {
                let mut status = autopilot.status.clone();
                status.acks = autopilot.take_acks();
                f.step(t, Some(&est), &status)
            });
            last_step_t = t;
            let sent = send.and_then(|_| match &step {
                Some(o) => act(&mut autopilot, t, o),
                None => Ok(()),
            });
            // The trajectory line goes first: once a lockstep harness has the estimate, the
            // file already holds it.
            if let Some(w) = tum.as_mut() {
                if let Err(e) = write_tum(w, t, &est) {
                    note!("--trajectory-out: {e}");
                    return 1;
                }
            }
            if let Err(e) = sent.and_then(|_| autopilot.end_frame()) {
                note!("--mavlink {}: write failed: {e}", link.path);
                return 1;
            }
            if frames == 1 {
                note!("orthonav: first frame at scan time {t:.3} s");
            }
            if let Some(o) = step {
                outcome = outcome.or(finished(&o, &flight));
            }
        }

        // The horizontal scanner is silent: the flight still steps on the autopilot's clock so
        // that a lost scanner in the air leads to hold and landing.
        if let (Some(f), Some(off), Some(boot)) =
            (flight.as_mut(), clock_offset, autopilot.boot_time_s)
        {
            let t = boot + off;
            let silent = last_scan_t.is_some_and(|s| t - s > SCAN_SILENCE_S);
            if silent && t - last_step_t >= BLIND_STEP_S {
                last_step_t = t;
                let mut status = autopilot.status.clone();
                status.acks = autopilot.take_acks();
                let o = f.step(t, None, &status);
                heartbeat_if_due(&mut autopilot, &mut next_heartbeat, t);
                let sent = act(&mut autopilot, t, &o).and_then(|_| autopilot.end_frame());
                if let Err(e) = sent {
                    note!("--mavlink {}: write failed: {e}", link.path);
                    return 1;
                }
                outcome = outcome.or(finished(&o, &flight));
            }
        }

        if let Some(code) = outcome {
            if let Some(w) = tum.as_mut() {
                let _ = w.flush();
            }
            // Let the last frame's bytes leave before exiting.
            let deadline = Instant::now() + Duration::from_millis(500);
            while autopilot.wants_write() && Instant::now() < deadline {
                if autopilot.flush().is_err() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            note!("orthonav: {}", cost.summary());
            note!("orthonav: exit {code} after {frames} frames");
            return code;
        }
    }
}

/// Send HEARTBEAT at 1 Hz of scan time.
fn heartbeat_if_due(autopilot: &mut Autopilot, next: &mut Option<f64>, t: f64) {
    let due = next.is_none_or(|n| t >= n);
    if due && autopilot.send_heartbeat().is_ok() {
        // Step from the schedule, not from t, so the rate stays 1 Hz; restart it after a long
        // gap.
        *next = Some(match *next {
            Some(n) if t - n < 1.0 => n + 1.0,
            _ => t + 1.0,
        });
    }
}

/// Send a step's setpoint and command; report its text.
fn act(autopilot: &mut Autopilot, t: f64, o: &FlightOutput) -> std::io::Result<()> {
    if let Some(r) = &o.report {
        note!("flight [{t:.3} s] {:?}: {r}", o.phase);
        if matches!(o.phase, Phase::Hold | Phase::Failed) {
            autopilot.send_statustext(&format!("orthonav: {r}"))?;
        }
    }
    if o.phase != Phase::Done {
        autopilot.send_setpoint(t, &o.setpoint)?;
    }
    if let Some(c) = o.command {
        autopilot.send_command(c, 1)?;
    }
    Ok(())
}

fn finished<G: orthonav::flight::Guidance>(
    o: &FlightOutput,
    flight: &Option<Flight<G>>,
) -> Option<i32> {
    match o.phase {
        Phase::Done => Some(0),
        Phase::Failed => {
            let why = flight
                .as_ref()
                .and_then(|f| f.failure())
                .unwrap_or("unknown");
            note!("orthonav: mission failed: {why}");
            Some(1)
        }
        _ => None,
    }
}

/// One TUM line: t x y z qx qy qz qw, map frame (yaw only; roll and pitch are the autopilot's).
fn write_tum(w: &mut impl Write, t: f64, e: &Estimate) -> std::io::Result<()> {
    let (qz, qw) = ((e.yaw / 2.0).sin(), (e.yaw / 2.0).cos());
    writeln!(
        w,
        "{t:.6} {:.6} {:.6} {:.6} 0.000000 0.000000 {qz:.6} {qw:.6}",
        e.x, e.y, e.z
    )?;
    w.flush()
}

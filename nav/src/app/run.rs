//! The main loop: one thread polls the two scanners and the autopilot.
//!
//! On each complete horizontal scan, first everything already readable on the MAVLink link is
//! handled (newest attitude, heartbeat, acks), then every complete vertical scan, then the
//! horizontal frame: localizer, flight step, HEARTBEAT when due, VISION_POSITION_ESTIMATE, the
//! setpoint and any command written together, a TUM line. Time is the horizontal scanner's
//! timestamps (and, while it is silent, the autopilot's boot clock mapped onto them), never the
//! wall clock, so two runs fed the same bytes write the same bytes. The wall clock only bounds
//! poll(2) and paces reconnection.

mod frame;
mod trust;

use super::autopilot::Autopilot;
use super::cli::Setup;
use super::cost::FrameCost;
use super::lidar::Lidar;
use super::port::Port;
use super::timeline::Timeline;
use orthonav::config::Config;
use orthonav::control::Rpt;
use orthonav::flight::{Flight, FlightConfig, MethodGuidance};
use orthonav::integrity::Integrity;
use orthonav::localizer::Localizer;
use orthonav::scan::Scan;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::time::{Duration, Instant};

/// poll(2) timeout: liveness only.
const POLL_MS: i32 = 50;

/// The exit status a stage ends the run with when it fails (its note already written).
type Exit = i32;

/// Exit status: 0 mission done (or localize-only ended), 1 failure while running, 2 bad setup.
pub fn run(setup: Setup) -> i32 {
    let mut nav = match Navigator::open(setup) {
        Ok(n) => n,
        Err(code) => return code,
    };
    super::stop::install();
    loop {
        match nav.turn() {
            Ok(None) => {}
            Ok(Some(code)) | Err(code) => return code,
        }
    }
}

/// The localizer and the two scan timelines, made once both scanners stream.
struct Tracking {
    localizer: Localizer,
    timeline_h: Timeline,
    timeline_v: Timeline,
    /// Seconds per revolution of the vertical scanner.
    vertical_period: f64,
}

/// poll(2) results by link.
struct Revents([i16; 3]);

const AUTOPILOT: usize = 0;
const LIDAR_H: usize = 1;
const LIDAR_V: usize = 2;
const GONE: i16 = libc::POLLHUP | libc::POLLERR | libc::POLLNVAL;

impl Revents {
    fn writable(&self, link: usize) -> bool {
        self.0[link] & libc::POLLOUT != 0
    }
    /// Readable, or hung up (the last bytes still to read).
    fn readable(&self, link: usize) -> bool {
        self.0[link] & (libc::POLLIN | GONE) != 0
    }
    fn gone(&self, link: usize) -> bool {
        self.0[link] & GONE != 0
    }
}

/// Everything the main loop keeps between two polls.
struct Navigator {
    link_path: String,
    config: Config,
    autopilot: Autopilot,
    lidar_h: Lidar,
    lidar_v: Lidar,
    tum: Option<BufWriter<File>>,
    flight: Option<Flight<MethodGuidance>>,
    tracking: Option<Tracking>,
    /// Vertical scans read since the last horizontal frame.
    pending_v: Vec<Scan>,
    next_heartbeat: Option<f64>,
    boot_heartbeat: Option<f64>,
    /// Horizontal-timeline time of the frame after the newest vertical scan.
    vertical_at: Option<f64>,
    last_scan_t: Option<f64>,
    /// Scan time minus autopilot boot time at the last frame: maps the autopilot's clock onto
    /// the scan timeline while the horizontal scanner is silent.
    clock_offset: Option<f64>,
    last_step_t: f64,
    last_wait_note: Instant,
    frames: u64,
    cost: FrameCost,
    /// The judgement of the localization the flight relies on (`None`: off, or localize only).
    integrity: Option<Integrity>,
}

impl Navigator {
    /// Open the links and the trajectory file, make the flight; a failure is exit status 2.
    fn open(setup: Setup) -> Result<Navigator, Exit> {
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
                return Err(2);
            }
        };
        let autopilot = Autopilot::new(port, &link.path, link.baud);
        let tum = match &args.trajectory_out {
            Some(p) => match File::create(p) {
                Ok(f) => Some(BufWriter::new(f)),
                Err(e) => {
                    note!("--trajectory-out {}: {e}", p.display());
                    return Err(2);
                }
            },
            None => None,
        };
        let start = Instant::now();
        let lidar_h = Lidar::new(
            "lidar-h",
            &args.lidar_h.to_string_lossy(),
            Some(f64::from(args.rate)),
            start,
        );
        let lidar_v = Lidar::new("lidar-v", &args.lidar_v.to_string_lossy(), None, start);
        let flight_cfg = FlightConfig {
            a_max: config.reference_accel_mps2,
            ..FlightConfig::default()
        };
        let flight = (!args.localize_only).then(|| {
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
        let integrity = (config.integrity && !args.localize_only).then(|| Integrity::new(&config));
        Ok(Navigator {
            link_path: link.path,
            config,
            autopilot,
            lidar_h,
            lidar_v,
            tum,
            flight,
            tracking: None,
            pending_v: Vec::new(),
            next_heartbeat: None,
            boot_heartbeat: None,
            vertical_at: None,
            last_scan_t: None,
            clock_offset: None,
            last_step_t: f64::NEG_INFINITY,
            last_wait_note: start,
            frames: 0,
            cost: FrameCost::new(),
            integrity,
        })
    }

    /// One pass of the loop: wait for the links, move their bytes, run the frames they
    /// completed. `Some(status)` when the run is over.
    fn turn(&mut self) -> Result<Option<i32>, Exit> {
        if super::stop::requested() {
            return Ok(Some(self.stopped()));
        }
        self.tick_links();
        let Some(revents) = self.poll()? else {
            return Ok(None);
        };
        let now = Instant::now();
        // Output first, so queued bytes leave before new ones are made.
        self.flush_links(&revents, now)?;
        let scans_h = self.read_horizontal(&revents, now);
        // A horizontal scan completes a frame: everything older on the other links first.
        self.read_autopilot(&revents, !scans_h.is_empty())?;
        self.read_vertical(&revents, !scans_h.is_empty(), now);
        if !self.start_tracking(now) {
            self.pending_v.clear();
            return Ok(None);
        }
        let outcome = self.frames(scans_h)?;
        let outcome = outcome.or(self.blind_step()?);
        Ok(outcome.map(|code| self.finish(code)))
    }

    /// Ended from outside (SIGTERM or SIGINT): say what the flight cost, then go.
    fn stopped(&self) -> i32 {
        note!("orthonav: {}", self.cost.summary());
        note!("orthonav: stopped by a signal after {} frames", self.frames);
        0
    }

    /// Reconnection and command pacing on the wall clock.
    fn tick_links(&mut self) {
        let now = Instant::now();
        let boot = self.autopilot.input.boot_time_s;
        // While the horizontal scanner streams, its frames pace the vertical one's reopening.
        let frame_paced = self.lidar_h.streaming();
        self.lidar_h.tick(now, boot, false);
        self.lidar_v.tick(now, boot, frame_paced);
        self.autopilot.tick(now);
    }

    /// Wait for any link to be readable (or writable with bytes queued); `None` when a signal
    /// interrupted the wait.
    fn poll(&mut self) -> Result<Option<Revents>, Exit> {
        let mut fds = Vec::with_capacity(3);
        let entries: [(Option<i32>, bool); 3] = [
            (self.autopilot.fd(), self.autopilot.wants_write()),
            (self.lidar_h.fd(), self.lidar_h.wants_write()),
            (self.lidar_v.fd(), self.lidar_v.wants_write()),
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
                return Err(1);
            }
            return Ok(None);
        }
        let mut revents = [0i16; 3];
        for (k, &i) in which.iter().enumerate() {
            revents[i] = fds[k].revents;
        }
        Ok(Some(Revents(revents)))
    }

    fn flush_links(&mut self, revents: &Revents, now: Instant) -> Result<(), Exit> {
        if revents.writable(AUTOPILOT) {
            if let Err(e) = self.autopilot.flush() {
                return Err(self.link_failed("write", e));
            }
        }
        if revents.writable(LIDAR_H) {
            self.lidar_h.flush(now);
        }
        if revents.writable(LIDAR_V) {
            self.lidar_v.flush(now);
        }
        Ok(())
    }

    fn read_horizontal(&mut self, revents: &Revents, now: Instant) -> Vec<Scan> {
        let mut scans_h = Vec::new();
        if revents.readable(LIDAR_H) {
            self.lidar_h.on_readable(now, &mut scans_h);
            // A hung-up tty also reports POLLIN (reads return end of file): hang-up wins once
            // the last bytes are read.
            if revents.gone(LIDAR_H) {
                self.lidar_h.hang_up(now);
            }
        }
        scans_h
    }

    fn read_autopilot(&mut self, revents: &Revents, frame_due: bool) -> Result<(), Exit> {
        if !(frame_due || revents.readable(AUTOPILOT)) {
            return Ok(());
        }
        if let Err(e) = self.autopilot.drain() {
            return Err(self.link_failed("read", e));
        }
        if revents.gone(AUTOPILOT) {
            self.autopilot.lost("hang-up");
        }
        // Before the first frame there is no scan time: HEARTBEAT follows the autopilot's
        // boot clock (message content, so still deterministic) to announce us meanwhile.
        if self.frames == 0 {
            if let Some(boot) = self.autopilot.input.boot_time_s {
                frame::heartbeat_if_due(&mut self.autopilot, &mut self.boot_heartbeat, boot);
                if let Err(e) = self.autopilot.end_frame() {
                    return Err(self.link_failed("write", e));
                }
            }
        }
        Ok(())
    }

    fn read_vertical(&mut self, revents: &Revents, frame_due: bool, now: Instant) {
        if frame_due || revents.readable(LIDAR_V) {
            self.lidar_v.on_readable(now, &mut self.pending_v);
            if revents.gone(LIDAR_V) {
                self.lidar_v.hang_up(now);
            }
        }
    }

    /// Make the localizer once both scanners have told their geometry; false while waiting.
    fn start_tracking(&mut self, now: Instant) -> bool {
        if self.tracking.is_none() {
            if let (Some(h), Some(v)) = (self.lidar_h.geometry(), self.lidar_v.geometry()) {
                note!("orthonav: both scanners streaming: localizing");
                self.tracking = Some(Tracking {
                    localizer: Localizer::new(&self.config, h, v),
                    timeline_h: Timeline::new("lidar-h", h.scan_period_s),
                    timeline_v: Timeline::new("lidar-v", v.scan_period_s),
                    vertical_period: v.scan_period_s,
                });
            } else if now - self.last_wait_note > Duration::from_secs(5) {
                self.last_wait_note = now;
                note!(
                    "orthonav: waiting for the scanners (horizontal {}, vertical {})",
                    if self.lidar_h.streaming() {
                        "up"
                    } else {
                        "down"
                    },
                    if self.lidar_v.streaming() {
                        "up"
                    } else {
                        "down"
                    }
                );
            }
        }
        self.tracking.is_some()
    }

    /// The run is over: let the last frame's bytes leave, say what it cost.
    fn finish(&mut self, code: i32) -> i32 {
        if let Some(w) = self.tum.as_mut() {
            let _ = w.flush();
        }
        let deadline = Instant::now() + Duration::from_millis(500);
        while self.autopilot.wants_write() && Instant::now() < deadline {
            if self.autopilot.flush().is_err() {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        note!("orthonav: {}", self.cost.summary());
        note!("orthonav: exit {code} after {} frames", self.frames);
        code
    }

    /// A read or write on the MAVLink link failed: the run ends with status 1.
    fn link_failed(&self, what: &str, e: std::io::Error) -> Exit {
        note!("--mavlink {}: {what} failed: {e}", self.link_path);
        1
    }
}

//! One Hokuyo scanner on a serial path: handshake, continuous scans, reconnection.
//!
//! Handshake (docs/SCIP.md 6.1, 8): an empty line (clears a half-sent command), `SCIP2.0` (a
//! URG-04LX starts in SCIP 1.1; a SCIP 2.0 sensor answers 0E, harmless), `QT` (stops a stream
//! left running), then `PP` for the geometry, never assumed per model, then `MD` over the whole
//! measurable range with the scan interval that gives the requested rate, cluster 1, count 00
//! (unlimited). On a read error or a vanished path (a USB re-enumeration) the path is reopened
//! periodically and the handshake runs again; the program keeps running.
//!
//! Wall-clock instants here only pace retries and detect silence; no computed output depends
//! on them (scan time comes from the device's timestamps).

use super::port::Port;
use orthonav::scan::{Scan, ScanGeometry};
use orthonav::scip::{parse_pp, Command, Encoding, Event, StreamParser};
use std::time::{Duration, Instant};

/// Between reopen attempts of a vanished device.
const REOPEN_PERIOD: Duration = Duration::from_millis(200);
/// A handshake step without its answer is repeated after this long.
const STEP_TIMEOUT: Duration = Duration::from_millis(1500);
/// No scan while streaming for this long of the autopilot's clock (the world moved on, so the
/// scanner should have): restart the handshake on the open port. In lockstep a harness that
/// holds time holds that clock too, so a slow harness does not look like a silent scanner.
const SILENCE_TIMEOUT_S: f64 = 2.0;
/// Without the autopilot's clock, wall-clock silence this long restarts it. With that clock, the
/// wall has no say (a wall-clock minimum made a lockstep run restart or not by the machine's
/// speed: a 2 s gap differed between an idle and a busy machine).
const SILENCE_TIMEOUT_WALL: Duration = Duration::from_secs(10);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    /// No open port; try again at the instant.
    Closed(Instant),
    /// Waiting for the answer to QT.
    Stopping(Instant),
    /// Waiting for PP.
    Parameters(Instant),
    /// MD sent; scans flow.
    Streaming(Instant),
}

pub struct Lidar {
    pub name: &'static str,
    path: String,
    /// Requested output rate, Hz; `None` for every scan the device makes.
    rate_hz: Option<f64>,
    port: Option<Port>,
    parser: StreamParser,
    state: State,
    geometry: Option<ScanGeometry>,
    reported_drops: u64,
    /// Successful opens so far: a new value means the device may have restarted its clock.
    pub epoch: u32,
    /// The autopilot's boot time when the last scan (or the stream start) was seen.
    boot_at_scan: Option<f64>,
    boot_now: Option<f64>,
}

impl Lidar {
    pub fn new(name: &'static str, path: &str, rate_hz: Option<f64>, now: Instant) -> Lidar {
        Lidar {
            name,
            path: path.to_string(),
            rate_hz,
            port: None,
            parser: StreamParser::new(),
            state: State::Closed(now),
            geometry: None,
            reported_drops: 0,
            epoch: 0,
            boot_at_scan: None,
            boot_now: None,
        }
    }

    /// The geometry learnt from PP, once known.
    pub fn geometry(&self) -> Option<ScanGeometry> {
        self.geometry
    }

    pub fn streaming(&self) -> bool {
        matches!(self.state, State::Streaming(_))
    }

    pub fn fd(&self) -> Option<i32> {
        self.port.as_ref().map(Port::fd)
    }

    pub fn wants_write(&self) -> bool {
        self.port.as_ref().is_some_and(Port::wants_write)
    }

    pub fn flush(&mut self, now: Instant) {
        if let Some(p) = self.port.as_mut() {
            if let Err(e) = p.flush() {
                self.lost(now, &e.to_string());
            }
        }
    }

    fn send(&mut self, now: Instant, bytes: &[u8]) {
        if let Some(p) = self.port.as_mut() {
            if let Err(e) = p.send(bytes) {
                self.lost(now, &e.to_string());
            }
        }
    }

    fn send_command(&mut self, now: Instant, cmd: &Command) {
        match cmd.encode(None) {
            Ok(bytes) => self.send(now, &bytes),
            Err(e) => note!("{}: cannot encode {cmd:?}: {e}", self.name),
        }
    }

    fn lost(&mut self, now: Instant, why: &str) {
        if self.port.take().is_some() {
            note!(
                "{}: device lost ({why}): reopening {}",
                self.name,
                self.path
            );
        }
        self.state = State::Closed(now + REOPEN_PERIOD);
    }

    fn begin_handshake(&mut self, now: Instant) {
        self.parser.reset();
        self.state = State::Stopping(now);
        self.send(now, b"\n");
        self.send_command(now, &Command::Scip2);
        self.send_command(now, &Command::Qt);
    }

    /// Retries, reopening and silence detection; `boot_time_s` is the autopilot's newest clock.
    /// With `frame_paced` a closed device waits for `reopen_now` instead of the wall clock.
    pub fn tick(&mut self, now: Instant, boot_time_s: Option<f64>, frame_paced: bool) {
        self.boot_now = boot_time_s;
        match self.state {
            State::Closed(at) if !frame_paced && now >= at => self.try_open(now),
            State::Stopping(at) | State::Parameters(at) if now - at > STEP_TIMEOUT => {
                note!(
                    "{}: no answer to the handshake: starting it again",
                    self.name
                );
                self.begin_handshake(now);
            }
            State::Streaming(at) if self.silent(now - at) => {
                note!("{}: no scan for too long: restarting", self.name);
                self.begin_handshake(now);
            }
            _ => {}
        }
    }

    /// Reopen a closed device now, whatever the wall clock says. The vertical scanner lost
    /// while the horizontal one streams is retried at each horizontal frame, before its
    /// answer: a lockstep harness then sees the reopen and the handshake at that frame's
    /// instant, where a wall-clock retry lands wherever the harness has got to.
    pub fn reopen_now(&mut self, now: Instant) {
        if matches!(self.state, State::Closed(_)) {
            self.try_open(now);
        }
    }

    fn try_open(&mut self, now: Instant) {
        match Port::open(&self.path, 115_200) {
            Ok(p) => {
                note!("{}: opened {}", self.name, self.path);
                self.epoch += 1;
                self.port = Some(p);
                self.begin_handshake(now);
            }
            Err(_) => self.state = State::Closed(now + REOPEN_PERIOD),
        }
    }

    /// Read what is available; complete scans are appended to `scans`.
    pub fn on_readable(&mut self, now: Instant, scans: &mut Vec<Scan>) {
        let mut buf = Vec::new();
        let result = match self.port.as_mut() {
            Some(p) => p.read_available(&mut buf),
            None => return,
        };
        let mut events = Vec::new();
        self.parser.push(&buf, &mut events);
        for ev in events {
            self.handle(now, ev, scans);
        }
        if let Err(e) = result {
            self.lost(now, &e.to_string());
        }
    }

    /// The device hung up (POLLHUP/POLLERR) after its data was read.
    pub fn hang_up(&mut self, now: Instant) {
        self.lost(now, "hang-up");
    }

    fn silent(&self, wall: Duration) -> bool {
        match (self.boot_now, self.boot_at_scan) {
            (Some(now), Some(at)) => now - at > SILENCE_TIMEOUT_S || wall > SILENCE_TIMEOUT_WALL,
            _ => wall > SILENCE_TIMEOUT_WALL,
        }
    }

    fn handle(&mut self, now: Instant, ev: Event, scans: &mut Vec<Scan>) {
        match ev {
            Event::Scan(s) => {
                if let State::Streaming(_) = self.state {
                    self.state = State::Streaming(now);
                    self.boot_at_scan = self.boot_now;
                    scans.push(s);
                }
            }
            Event::Dropped(why) => {
                let n = self.parser.dropped;
                // Faults can drop many messages; report the first few and then every 100th.
                if n <= 5 || n.is_multiple_of(100) {
                    note!("{}: dropped a message ({why}); {n} so far", self.name);
                }
                self.reported_drops = n;
            }
            Event::Reply(r) => match (self.state, r.command()) {
                (State::Stopping(_), b"QT") => {
                    self.state = State::Parameters(now);
                    self.send_command(now, &Command::Pp);
                }
                (State::Parameters(_), b"PP") => match parse_pp(&r) {
                    Ok(g) => self.start_streaming(now, g),
                    Err(e) => note!("{}: bad PP reply ({e}): asking again", self.name),
                },
                (State::Streaming(_), c) if c.starts_with(b"M") && !r.ok() => {
                    note!(
                        "{}: MD refused with status {}: restarting",
                        self.name,
                        String::from_utf8_lossy(&r.status)
                    );
                    self.state = State::Stopping(now);
                }
                _ => {}
            },
        }
    }

    fn start_streaming(&mut self, now: Instant, g: ScanGeometry) {
        if let Some(old) = self.geometry {
            if old != g {
                note!(
                    "{}: geometry changed after reconnecting ({old:?} -> {g:?}); keeping the first",
                    self.name
                );
            }
        } else {
            note!(
                "{}: {} steps {}..{} front {} of {} per turn, {:.1} Hz, {}..{} mm",
                self.name,
                g.amax - g.amin + 1,
                g.amin,
                g.amax,
                g.afrt,
                g.ares,
                1.0 / g.scan_period_s,
                g.dmin_mm,
                g.dmax_mm
            );
            self.geometry = Some(g);
        }
        let g = self.geometry.unwrap_or(g);
        let skip = scan_interval(g.scan_period_s, self.rate_hz);
        let md = Command::Measure {
            encoding: Encoding::Distance3,
            start: g.amin,
            end: g.amax,
            cluster: 1,
            skip,
            count: 0,
        };
        self.send_command(now, &md);
        self.state = State::Streaming(now);
        self.boot_at_scan = self.boot_now;
    }
}

/// The MD scan-interval field (scans skipped between sent ones) for `rate_hz`: a 40 Hz
/// UTM-30LX gives 0 for 40 Hz and 3 for 10 Hz.
pub fn scan_interval(scan_period_s: f64, rate_hz: Option<f64>) -> u32 {
    match rate_hz {
        Some(r) if r > 0.0 && scan_period_s > 0.0 => {
            let every = (1.0 / scan_period_s / r).round();
            (every as u32).saturating_sub(1).min(9)
        }
        _ => 0,
    }
}

#[cfg(test)]
mod tests {
    use super::scan_interval;

    #[test]
    fn skip_gives_the_rate() {
        assert_eq!(scan_interval(0.025, Some(40.0)), 0);
        assert_eq!(scan_interval(0.025, Some(10.0)), 3);
        assert_eq!(scan_interval(0.1, Some(10.0)), 0);
        assert_eq!(scan_interval(0.1, None), 0);
    }
}

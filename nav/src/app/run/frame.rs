//! The work of one horizontal frame (vertical scans first, localizer, flight step, messages,
//! trajectory line) and of a flight step while the horizontal scanner is silent.

use super::{Exit, Navigator};
use crate::app::autopilot::Autopilot;
use orthonav::flight::{Flight, FlightOutput, Guidance, Phase};
use orthonav::localizer::{Attitude, Estimate};
use orthonav::scan::Scan;
use std::io::Write;
use std::time::Instant;

/// Silence of the horizontal scanner (autopilot clock) before flight steps run without it.
const SCAN_SILENCE_S: f64 = 0.25;
/// Vertical scanner periods without a scan after which the height counts as stale.
const VERTICAL_STALE_PERIODS: f64 = 5.0;
/// Period of those steps, seconds of autopilot time.
const BLIND_STEP_S: f64 = 0.1;

impl Navigator {
    /// Every horizontal scan read this turn, in order; the exit status once the flight ends.
    pub(super) fn frames(&mut self, scans_h: Vec<Scan>) -> Result<Option<i32>, Exit> {
        let mut outcome: Option<i32> = None;
        for scan in scans_h {
            if let Some(o) = self.frame(scan)? {
                outcome = outcome.or(finished(&o, &self.flight));
            }
        }
        Ok(outcome)
    }

    /// One horizontal frame; the flight's step when there is a flight.
    fn frame(&mut self, mut scan: Scan) -> Result<Option<FlightOutput>, Exit> {
        let att = self.autopilot.input.attitude.unwrap_or_default();
        let fresh_vertical = self.process_vertical(att);
        let Some(t) = self.scan_time(&scan) else {
            note!(
                "lidar-h: scan time {:.3} s did not advance: frame skipped",
                scan.timestamp_s
            );
            return Ok(None);
        };
        scan.timestamp_s = t;
        self.last_scan_t = Some(t);
        if fresh_vertical {
            self.vertical_at = Some(t);
        }
        self.dead_reckon(t);
        let est = self.localize(&scan, att, t);
        let flown = self.judge(&scan, att, est);
        self.frames += 1;
        self.sync_clocks(t);
        heartbeat_if_due(&mut self.autopilot, &mut self.next_heartbeat, t);
        let send = self
            .autopilot
            .send_vision(t, &flown.belief, self.autopilot.input.attitude);
        if let Some(f) = self.flight.as_mut() {
            f.set_coast(None);
        }
        let step = self.flight_step(t, flown.flight.as_ref());
        self.last_step_t = t;
        let sent = send.and_then(|_| match &step {
            Some(o) => act(&mut self.autopilot, t, o),
            None => Ok(()),
        });
        // A lost vertical scanner is retried here, before the answer (`Lidar::reopen_now`).
        self.lidar_v.reopen_now(Instant::now());
        // The trajectory line goes first: once a lockstep harness has the estimate, the file
        // already holds it.
        self.write_trajectory(t, &flown.belief)?;
        if let Err(e) = sent.and_then(|_| self.autopilot.end_frame()) {
            return Err(self.link_failed("write", e));
        }
        if self.frames == 1 {
            note!("orthonav: first frame at scan time {t:.3} s");
        }
        Ok(step)
    }

    /// The vertical scans read since the last frame, on their timeline; true when one counted.
    fn process_vertical(&mut self, att: Attitude) -> bool {
        let Some(tr) = self.tracking.as_mut() else {
            return false;
        };
        let mut fresh_vertical = false;
        for mut v in self.pending_v.drain(..) {
            let boot = self.autopilot.input.boot_time_s;
            if let Some(t) = tr.timeline_v.map(v.timestamp_s, self.lidar_v.epoch, boot) {
                v.timestamp_s = t;
                tr.localizer.process_vertical(&v, att);
                fresh_vertical = true;
            }
        }
        fresh_vertical
    }

    /// The horizontal scan's time on the scan timeline; `None` when it did not advance.
    fn scan_time(&mut self, scan: &Scan) -> Option<f64> {
        let tr = self.tracking.as_mut()?;
        let boot = self.autopilot.input.boot_time_s;
        tr.timeline_h
            .map(scan.timestamp_s, self.lidar_h.epoch, boot)
    }

    /// The attitude samples read since the last call, on the scan timeline, into the
    /// localizer's dead reckoning (it uses them only when the scans stop); those at `until` or
    /// later are dropped (a frame at `until` brings its own attitude).
    fn dead_reckon(&mut self, until: f64) {
        let log = self.autopilot.input.take_attitude_log();
        let (Some(tr), Some(off)) = (self.tracking.as_mut(), self.clock_offset) else {
            return;
        };
        for (boot, att) in log {
            let ts = boot + off;
            if ts < until {
                tr.localizer.propagate(ts, att);
                if let Some(i) = self.integrity.as_mut() {
                    i.gyro_sample(ts, att.yaw_rate);
                }
            }
        }
    }

    /// The localizer's frame, its cost measured, the height marked stale when the vertical
    /// scanner has been silent too long.
    fn localize(&mut self, scan: &Scan, att: Attitude, t: f64) -> Estimate {
        let Some(tr) = self.tracking.as_mut() else {
            return Estimate::default();
        };
        let started = Instant::now();
        let mut est = tr.localizer.process_horizontal(scan, att);
        self.cost.add(started.elapsed());
        // The localizer keeps the last height while the vertical scanner is silent (lost,
        // re-enumerating); beyond a few of its periods that height is stale, and the flight
        // must treat it so.
        let period = tr.vertical_period;
        let vertical_alive = self
            .vertical_at
            .is_some_and(|at| t - at <= VERTICAL_STALE_PERIODS * period);
        if !vertical_alive {
            est.height_ok = false;
        }
        if let Some(f) = self.flight.as_mut() {
            f.set_vertical_alive(vertical_alive);
        }
        est
    }

    /// Map the autopilot's clock onto this frame's time; the heartbeat schedule moves from the
    /// boot clock to scan time at the first frame.
    fn sync_clocks(&mut self, t: f64) {
        if let Some(boot) = self.autopilot.input.take_fresh_boot_time() {
            self.clock_offset = Some(t - boot);
        }
        if self.frames == 1 && self.boot_heartbeat.is_some() {
            // One was just sent on the boot clock: continue the 1 Hz from here.
            self.next_heartbeat = Some(t + 1.0);
        }
    }

    /// The flight's step with the autopilot's news since the last one.
    fn flight_step(&mut self, t: f64, est: Option<&Estimate>) -> Option<FlightOutput> {
        let f = self.flight.as_mut()?;
        let mut status = self.autopilot.input.status.clone();
        status.acks = self.autopilot.input.take_acks();
        Some(f.step(t, est, &status))
    }

    fn write_trajectory(&mut self, t: f64, est: &Estimate) -> Result<(), Exit> {
        if let Some(w) = self.tum.as_mut() {
            if let Err(e) = write_tum(w, t, est) {
                note!("--trajectory-out: {e}");
                return Err(1);
            }
        }
        Ok(())
    }

    /// The horizontal scanner is silent: the flight still steps on the autopilot's clock so
    /// that a lost scanner in the air leads to hold and landing.
    pub(super) fn blind_step(&mut self) -> Result<Option<i32>, Exit> {
        let (true, Some(off), Some(boot)) = (
            self.flight.is_some(),
            self.clock_offset,
            self.autopilot.input.boot_time_s,
        ) else {
            return Ok(None);
        };
        let t = boot + off;
        let silent = self.last_scan_t.is_some_and(|s| t - s > SCAN_SILENCE_S);
        if !(silent && t - self.last_step_t >= BLIND_STEP_S) {
            return Ok(None);
        }
        self.last_step_t = t;
        let coast = self.coast_estimate(t);
        if let Some(f) = self.flight.as_mut() {
            f.set_coast(coast);
        }
        let Some(o) = self.flight_step(t, None) else {
            return Ok(None);
        };
        heartbeat_if_due(&mut self.autopilot, &mut self.next_heartbeat, t);
        // With `coast_vision`, the dead-reckoned pose goes to the autopilot as vision while it
        // is within its bound, so that the autopilot does not declare its position lost.
        let vision = match &coast {
            Some(e) if self.config.coast_vision => {
                self.autopilot
                    .send_vision(t, e, self.autopilot.input.attitude)
            }
            _ => Ok(()),
        };
        let sent = vision
            .and_then(|_| act(&mut self.autopilot, t, &o))
            .and_then(|_| self.autopilot.end_frame());
        if let Err(e) = sent {
            return Err(self.link_failed("write", e));
        }
        Ok(finished(&o, &self.flight))
    }
}

impl Navigator {
    /// The localizer's dead-reckoned estimate at `t` while its uncertainty is within
    /// `dead_reckon_max_sigma_m`; `None` beyond (the flight then holds level and lands).
    fn coast_estimate(&mut self, t: f64) -> Option<Estimate> {
        self.dead_reckon(f64::INFINITY);
        let max_sigma = self.config.dead_reckon_max_sigma_m;
        let tr = self.tracking.as_mut()?;
        tr.localizer.propagate(t, self.autopilot.input.attitude?);
        let (e, sigma) = tr.localizer.coast_estimate()?;
        (sigma <= max_sigma).then_some(e)
    }
}

/// Send HEARTBEAT at 1 Hz of scan time.
pub(super) fn heartbeat_if_due(autopilot: &mut Autopilot, next: &mut Option<f64>, t: f64) {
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

/// The exit status once a step has ended the mission.
fn finished<G: Guidance>(o: &FlightOutput, flight: &Option<Flight<G>>) -> Option<i32> {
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

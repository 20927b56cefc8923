"""A recording of laser scans as the replay needs it: the scans, their geometry and stamps, the
reference poses where the log has them, and the other sensors a navigator may use (wheel
odometry, an IMU's attitude and yaw rate)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


class LogError(ValueError):
    """A log that cannot be read or replayed; the message names the file and what was wrong."""


@dataclass
class Scan:
    """One planar scan: beam i points at angle_min + i * angle_increment (counter-clockwise,
    radians); ranges in metres, inf, nan or 0 where there was no return."""

    t: float
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: np.ndarray
    # One revolution of the sensor, when the message says it (a LaserScan's time_increment or
    # scan_time), and which field said it.
    sweep_s: float | None = None
    sweep_from: str = ""

    @property
    def angle_max(self) -> float:
        return self.angle_min + (len(self.ranges) - 1) * self.angle_increment

    def normalized(self) -> Scan:
        """The same scan with a positive increment (some drivers sweep clockwise)."""
        if self.angle_increment >= 0:
            return self
        return Scan(self.t, self.angle_max, -self.angle_increment, self.range_min,
                    self.range_max, self.ranges[::-1].copy(), self.sweep_s, self.sweep_from)

    def valid_ranges(self) -> np.ndarray:
        """Ranges with every kind of no-return (inf, nan, 0, outside range_min..range_max) as inf."""
        r = np.asarray(self.ranges, dtype=float)
        ok = np.isfinite(r) & (r > 0) & (r >= self.range_min) & (r <= self.range_max)
        return np.where(ok, r, np.inf)


@dataclass
class LaserLog:
    """The scans of one recording, in time order, and its reference poses (t, x, y, yaw) when
    it has them (`poses` is None otherwise)."""

    source: Path
    scans: list[Scan]
    poses: np.ndarray | None = None  # (N, 4): t, x, y, yaw
    scan_topic: str = ""
    pose_topic: str = ""
    # What a scan's time marks: "first", its first beam (sensor_msgs/LaserScan's convention,
    # taken for CARMEN too), or "end", the end of the revolution (our own recordings).
    stamp: str = "first"
    # The wall grid angle, when the recording says it (our own recordings' navigator metadata).
    alpha_deg: float | None = None
    notes: list[str] = field(default_factory=list)
    # Wheel odometry (N, 4): t, x, y, yaw in its own frame; and its source ("ODOM lines", a topic).
    odometry: np.ndarray | None = None
    odometry_topic: str = ""
    # IMU (N, 4): t, roll, pitch (nan where the IMU gives no orientation), yaw rate (rad/s, CCW).
    imu: np.ndarray | None = None
    imu_topic: str = ""
    # One revolution of the sensor that took the scans (its sweep, not the time between logged
    # scans: a logger may keep one revolution in many) when the log says it or its format implies
    # a known sensor, and what said it; None: the log says nothing (harness/logreplay/scanner.py).
    sweep_s: float | None = None
    sweep_source: str = ""

    def __len__(self) -> int:
        return len(self.scans)

    @property
    def duration_s(self) -> float:
        return self.scans[-1].t - self.scans[0].t if len(self.scans) > 1 else 0.0

    def period_s(self) -> float:
        """The scan period: the median time between scans (robust to a dropped scan)."""
        if len(self.scans) < 2:
            raise LogError(f"{self.source}: {len(self.scans)} scan(s); a replay needs at least 2")
        dt = np.diff([s.t for s in self.scans])
        p = float(np.median(dt))
        if not p > 0:
            raise LogError(f"{self.source}: scan timestamps do not advance (median step {p} s); "
                           "replay in file order with --timestamps scan-order RATE")
        return p

    def check(self) -> LaserLog:
        """Sort by time, put every scan in counter-clockwise order and check that all scans share
        one geometry (one emulated device has one PP table)."""
        if not self.scans:
            where = f" on {self.scan_topic}" if self.scan_topic else ""
            raise LogError(f"{self.source}: no laser scans{where}")
        self.scans = sorted((s.normalized() for s in self.scans), key=lambda s: s.t)
        first = self.scans[0]
        for i, s in enumerate(self.scans):
            if len(s.ranges) != len(first.ranges):
                raise LogError(f"{self.source}: scan {i} at t={s.t:.6f} has {len(s.ranges)} beams, "
                               f"the first has {len(first.ranges)}")
            if (abs(s.angle_min - first.angle_min) > 1e-4
                    or abs(s.angle_increment - first.angle_increment) > 1e-7):
                raise LogError(f"{self.source}: scan {i} at t={s.t:.6f} changes the beam geometry")
        if not first.angle_increment > 0 or not math.isfinite(first.angle_increment):
            raise LogError(f"{self.source}: angle increment {first.angle_increment!r} is not usable")
        if self.sweep_s is None:
            said = [s for s in self.scans if s.sweep_s is not None and s.sweep_s > 0]
            if said:
                self.sweep_s = float(np.median([s.sweep_s for s in said]))
                self.sweep_source = said[0].sweep_from
        self.poses = _time_ordered(self.poses)
        self.odometry = _time_ordered(self.odometry)
        self.imu = _time_ordered(self.imu)
        return self

    def in_scan_order(self, rate_hz: float) -> LaserLog:
        """The log with broken stamps (rounded, stuck, out of order) replaced: scan k of the file
        at k / rate_hz; reference poses matched to scans by index when there is one per scan,
        else dropped (nothing else ties them to a scan). Odometry and IMU stamps share the
        scans' defect, so they are withheld. Call before `check` (which sorts by time)."""
        n = len(self.scans)
        t = np.arange(n) / rate_hz
        for k, s in enumerate(self.scans):
            s.t = float(t[k])
        if self.poses is not None:
            p = np.asarray(self.poses, dtype=float).reshape(-1, 4)
            if len(p) == n:
                p = p.copy()
                p[:, 0] = t
                self.poses = p
            else:
                self.notes.append(f"--timestamps scan-order: {len(p)} reference poses for {n} "
                                  "scans cannot be matched by index: not scored")
                self.poses, self.pose_topic = None, ""
        if self.odometry is not None or self.imu is not None:
            self.notes.append("--timestamps scan-order: odometry and IMU withheld (their stamps "
                              "cannot be matched to the scans)")
        self.odometry = self.imu = None
        self.odometry_topic = self.imu_topic = ""
        return self

    def window(self, start: Bound | None, end: Bound | None) -> LaserLog:
        """The scans from `start` up to `end` (seconds from the first scan, or scan indices; see
        `Bound`), with the other streams cut to the same time span. Call after `check`."""
        t0 = self.scans[0].t
        ts = np.array([s.t for s in self.scans])
        keep = np.ones(len(ts), dtype=bool)
        idx = np.arange(len(ts))
        if start is not None:
            keep &= (idx >= start.value) if start.index else (ts - t0 >= start.value - 1e-9)
        if end is not None:
            keep &= (idx < end.value) if end.index else (ts - t0 <= end.value + 1e-9)
        scans = [s for s, k in zip(self.scans, keep, strict=True) if k]
        if len(scans) < 2:
            raise LogError(f"{self.source}: --start/--end keep {len(scans)} of {len(self.scans)} "
                           "scans; a replay needs at least 2")
        lo, hi = scans[0].t, scans[-1].t
        margin = 1.0  # seconds of the other streams kept either side (interpolation near the ends)
        self.scans = scans
        self.poses = _between(self.poses, lo, hi, margin)
        self.odometry = _between(self.odometry, lo, hi, margin)
        self.imu = _between(self.imu, lo, hi, margin)
        if self.poses is None:
            self.pose_topic = ""
        if self.odometry is None:
            self.odometry_topic = ""
        if self.imu is None:
            self.imu_topic = ""
        return self


@dataclass(frozen=True)
class Bound:
    """One end of `--start`/`--end`: seconds from the first scan, or (`index`) a scan index."""

    value: float
    index: bool = False

    @staticmethod
    def parse(text: str) -> Bound:
        """`12.5` or `12.5s`: seconds from the first scan; `300scan`: scan index 300."""
        raw = text.strip().lower()
        index = raw.endswith("scan")
        num = raw[:-4] if index else raw.removesuffix("s")
        try:
            v = int(num) if index else float(num)
        except ValueError:
            raise ValueError(f"{text!r}: expected seconds from the first scan (12.5) or a scan "
                             "index with the suffix 'scan' (300scan)") from None
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"{text!r}: must be 0 or more")
        return Bound(float(v), index)


def _time_ordered(a: np.ndarray | None) -> np.ndarray | None:
    if a is None:
        return None
    p = np.asarray(a, dtype=float)
    p = p.reshape(-1, p.shape[-1]) if p.ndim else p.reshape(0, 1)
    return p[np.argsort(p[:, 0], kind="stable")] if len(p) else None


def _between(a: np.ndarray | None, lo: float, hi: float, pad: float) -> np.ndarray | None:
    if a is None:
        return None
    a = a[(a[:, 0] >= lo - pad) & (a[:, 0] <= hi + pad)]
    return a if len(a) else None

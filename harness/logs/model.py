"""A recording of laser scans as the replay needs it: the scans, their geometry and stamps, and
the reference poses where the log has them."""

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

    @property
    def angle_max(self) -> float:
        return self.angle_min + (len(self.ranges) - 1) * self.angle_increment

    def normalized(self) -> Scan:
        """The same scan with a positive increment (some drivers sweep clockwise)."""
        if self.angle_increment >= 0:
            return self
        return Scan(self.t, self.angle_max, -self.angle_increment, self.range_min,
                    self.range_max, self.ranges[::-1].copy())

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
            raise LogError(f"{self.source}: scan timestamps do not advance (median step {p} s)")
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
        if self.poses is not None:
            p = np.asarray(self.poses, dtype=float).reshape(-1, 4)
            self.poses = p[np.argsort(p[:, 0], kind="stable")] if len(p) else None
        return self

"""CARMEN text logs: FLASER (and RLASER), ROBOTLASERn and RAWLASERn lines.

    FLASER n r1..rn x y theta odom_x odom_y odom_theta timestamp hostname logger_timestamp
    ROBOTLASERn type start_angle fov resolution max_range accuracy remission_mode
        n r1..rn m e1..em laser_x laser_y laser_theta robot_x robot_y robot_theta
        tv rv forward_safety_dist side_safety_dist turn_axis timestamp hostname logger_timestamp
    RAWLASERn type start_angle fov resolution max_range accuracy remission_mode
        n r1..rn m e1..em timestamp hostname logger_timestamp

    ODOM x y theta tv rv accel timestamp hostname logger_timestamp

The reference poses are the laser pose fields (x y theta): in a corrected log (a gmapping or
scan-matcher output, .clf) those are the corrected poses; in a raw log they are odometry, which
is no reference, so a raw log replays but its score says little. Which laser to replay: `topic`
names a line keyword (FLASER, ROBOTLASER1, ...); by default ROBOTLASERn (it carries the beam
geometry), else FLASER, else RAWLASERn, whichever comes first in the file. ODOM lines are the
wheel odometry (lines stamped 0, which some loggers write between real ones, are dropped).

No CARMEN line gives the sweep's duration. The sensor is taken from the laser type of a
ROBOTLASERn or RAWLASERn line (CARMEN's SICK_LMS = 0, SICK_PLS = 1, HOKUYO_URG = 2,
SIMULATED_LASER = 3), and for FLASER lines, which have no type, and any type without a known
speed, it is CARMEN's usual scanner: a SICK LMS 2xx, whose mirror turns at 75 Hz whatever rate
the logger kept its scans at.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from harness.logs.model import LaserLog, LogError, Scan

LASER_KEYWORD = re.compile(r"^(FLASER|RLASER|ROBOTLASER\d+|RAWLASER\d+)$")
# FLASER has no geometry fields: CARMEN assumes a 180 degree SICK sweep centred on the front,
# and treats readings at the SICK's maximum (81.9 m) as no return.
FLASER_FOV = math.pi
FLASER_MAX_M = 81.9
# Fields after the readings of a ROBOTLASER line: laser pose 3, robot pose 3, tv rv 2, safety
# distances and turn axis 3, timestamp hostname logger_timestamp 3.
ROBOTLASER_TAIL = 14
# One mirror revolution of a SICK LMS 2xx (75 Hz) and of a Hokuyo URG-04LX (600 rpm).
SICK_LMS_SWEEP_S = 1.0 / 75.0
URG_SWEEP_S = 0.1
# Laser type -> (sensor, sweep); other types are taken as the SICK LMS.
LASER_TYPES = {0: ("SICK LMS", SICK_LMS_SWEEP_S), 2: ("Hokuyo URG", URG_SWEEP_S)}


def _flaser_increment(n: int) -> float:
    # 181 or 361 readings span both ends of the sweep; 180 or 360 are one per 1 or 0.5 degrees.
    return FLASER_FOV / (n - 1) if n % 2 == 1 else FLASER_FOV / n


class _Line:
    """The fields of one line with a cursor, so that a short line names what is missing."""

    def __init__(self, path: Path, lineno: int, words: list[str]) -> None:
        self.path, self.lineno, self.words, self.i = path, lineno, words, 1
        self.laser_type: str | None = None  # the type field of a ROBOTLASERn/RAWLASERn line

    def fail(self, what: str) -> LogError:
        return LogError(f"{self.path}:{self.lineno}: {self.words[0]}: {what}")

    def take(self, what: str, n: int = 1) -> list[str]:
        if self.i + n > len(self.words):
            raise self.fail(f"line ends before {what} (field {self.i + 1} of {len(self.words)}; "
                            "truncated?)")
        out = self.words[self.i:self.i + n]
        self.i += n
        return out

    def floats(self, what: str, n: int = 1) -> list[float]:
        raw = self.take(what, n)
        try:
            return [float(x) for x in raw]
        except ValueError:
            bad = next(x for x in raw if not _is_float(x))
            raise self.fail(f"{what}: {bad!r} is not a number") from None

    def count(self, what: str) -> int:
        (raw,) = self.take(what)
        try:
            n = int(raw)
        except ValueError:
            raise self.fail(f"{what}: {raw!r} is not a count") from None
        if n < 0:
            raise self.fail(f"{what}: {n} is negative")
        return n

    def done(self) -> None:
        if self.i != len(self.words):
            raise self.fail(f"{len(self.words) - self.i} field(s) more than the format has")


def _is_float(x: str) -> bool:
    try:
        float(x)
    except ValueError:
        return False
    return True


def _flaser(ln: _Line) -> tuple[Scan, tuple[float, float, float] | None]:
    n = ln.count("the number of readings")
    if n < 2:
        raise ln.fail(f"{n} readings; a scan needs at least 2")
    r = ln.floats(f"the {n} readings", n)
    x, y, th = ln.floats("the laser pose x y theta", 3)
    ln.floats("the odometry pose", 3)
    (t,) = ln.floats("the timestamp")
    ln.take("the hostname")
    ln.floats("the logger timestamp")
    ln.done()
    scan = Scan(t, -FLASER_FOV / 2, _flaser_increment(n), 0.0, FLASER_MAX_M, np.asarray(r))
    # Readings at the maximum are CARMEN's "no return".
    scan.ranges[scan.ranges >= FLASER_MAX_M] = np.inf
    return scan, (x, y, th)


def _laser_head(ln: _Line) -> tuple[float, float, float, np.ndarray]:
    (kind,) = ln.take("the laser type")
    ln.laser_type = kind
    start, _fov, res, max_range = ln.floats("start_angle fov resolution max_range", 4)
    ln.floats("accuracy and remission mode", 2)
    n = ln.count("the number of readings")
    if n < 2:
        raise ln.fail(f"{n} readings; a scan needs at least 2")
    r = np.asarray(ln.floats(f"the {n} readings", n))
    m = ln.count("the number of remissions")
    ln.floats(f"the {m} remissions", m)
    # CARMEN writes a missing return as the maximum range.
    r[r >= max_range] = np.inf
    return start, res, max_range, r


def _robotlaser(ln: _Line) -> tuple[Scan, tuple[float, float, float] | None]:
    start, res, max_range, r = _laser_head(ln)
    if len(ln.words) - ln.i < ROBOTLASER_TAIL:
        raise ln.fail(f"line ends {ROBOTLASER_TAIL - (len(ln.words) - ln.i)} field(s) short of "
                      "the poses, velocities and timestamps after the readings (truncated?)")
    x, y, th = ln.floats("the laser pose x y theta", 3)
    ln.floats("the robot pose, tv, rv, safety distances, turn axis", 8)
    (t,) = ln.floats("the timestamp")
    ln.take("the hostname")
    ln.floats("the logger timestamp")
    ln.done()
    return Scan(t, start, res, 0.0, max_range, r), (x, y, th)


def _rawlaser(ln: _Line) -> tuple[Scan, tuple[float, float, float] | None]:
    start, res, max_range, r = _laser_head(ln)
    (t,) = ln.floats("the timestamp")
    ln.take("the hostname")
    ln.floats("the logger timestamp")
    ln.done()
    return Scan(t, start, res, 0.0, max_range, r), None


def _odom(ln: _Line) -> tuple[float, float, float, float]:
    x, y, th = ln.floats("the pose x y theta", 3)
    ln.floats("tv rv accel", 3)
    (t,) = ln.floats("the timestamp")
    ln.take("the hostname")
    ln.floats("the logger timestamp")
    ln.done()
    return (t, x, y, th)


def _parse(ln: _Line) -> tuple[Scan, tuple[float, float, float] | None]:
    kw = ln.words[0]
    if kw in ("FLASER", "RLASER"):
        return _flaser(ln)
    if kw.startswith("ROBOTLASER"):
        return _robotlaser(ln)
    return _rawlaser(ln)


def sweep_of_type(keyword: str, kind: str | None) -> tuple[float, str]:
    """The sweep of the sensor a CARMEN laser line stands for, and why (see the module text)."""
    if kind is None:
        return SICK_LMS_SWEEP_S, f"{keyword} has no sensor fields: a SICK LMS at 75 Hz assumed"
    try:
        code = int(float(kind))
    except ValueError:
        code = -1
    if code in LASER_TYPES:
        name, sweep = LASER_TYPES[code]
        return sweep, f"{keyword} laser type {kind} ({name}, {1.0 / sweep:g} Hz)"
    return SICK_LMS_SWEEP_S, (f"{keyword} laser type {kind} of no known speed: a SICK LMS at "
                              "75 Hz assumed")


def read_carmen(path: Path, topic: str | None = None) -> LaserLog:
    """Read one laser's lines (the keyword `topic`, or the default above) of a CARMEN log."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise LogError(f"{path}: cannot read: {e.strerror or e}") from None
    lines: dict[str, list[tuple[int, list[str]]]] = {}
    odom: list[tuple[float, float, float, float]] = []
    for lineno, line in enumerate(text.splitlines(), 1):
        words = line.split()
        if words and LASER_KEYWORD.match(words[0]):
            lines.setdefault(words[0], []).append((lineno, words))
        elif words and words[0] == "ODOM":
            odom.append(_odom(_Line(path, lineno, words)))
    if topic is not None:
        if not LASER_KEYWORD.match(topic):
            raise LogError(f"{path}: {topic!r} is not a CARMEN laser keyword "
                           "(FLASER, RLASER, ROBOTLASERn, RAWLASERn)")
        if topic not in lines:
            have = ", ".join(sorted(lines)) or "none"
            raise LogError(f"{path}: no {topic} lines (laser lines in the log: {have})")
        keyword = topic
    else:
        if not lines:
            raise LogError(f"{path}: no FLASER, ROBOTLASERn or RAWLASERn lines: not a CARMEN "
                           "laser log")
        order = sorted(lines, key=lambda k: (not k.startswith("ROBOTLASER"), k != "FLASER",
                                             lines[k][0][0]))
        keyword = order[0]
    scans, poses = [], []
    kind: str | None = None
    for lineno, words in lines[keyword]:
        ln = _Line(path, lineno, words)
        scan, pose = _parse(ln)
        kind = kind if kind is not None else ln.laser_type
        scans.append(scan)
        if pose is not None:
            poses.append((scan.t, *pose))
    log = LaserLog(path, scans, scan_topic=keyword)
    log.sweep_s, log.sweep_source = sweep_of_type(keyword, kind)
    o = np.asarray([r for r in odom if r[0] > 0], dtype=float).reshape(-1, 4)
    if len(o) >= 2:
        log.odometry, log.odometry_topic = o, "ODOM lines"
    p = np.asarray(poses, dtype=float).reshape(-1, 4)
    # A logger without a pose source writes zeros: that is no reference.
    if len(p) and np.any(p[:, 1:] != 0.0):
        log.poses, log.pose_topic = p, f"{keyword} laser pose"
    return log

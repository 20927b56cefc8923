"""The replayed horizontal scanner: a SCIP device with the log's geometry (its PP table says
ARES, AMIN/AMAX/AFRT, DMIN/DMAX and SCAN as the recording's device would), whose range source
hands out the recorded ranges of scan k for the k-th revolution it measures, with no added noise.

Its motor turns at the speed of the sensor that took the scans (its sweep: `settle_sweep`), not
at the log's scan rate: a SICK LMS turns at 75 Hz and takes a scan in 13 ms even where the logger
kept one revolution in about 17. PP SCAN, II SCSP and the scans' per-step timing (docs/SCIP.md
2.12: step k is k / ARES of a revolution after the timestamp) all follow from that speed. Which
revolutions it sends is the log's (`ScanSchedule`): scan k is the revolution nearest k scan
periods after the first, whatever interval the client's MD asked for, so scans still arrive at
the log's rate as before (a SICK logged at 4.3 Hz: one revolution in 17 or 18).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from emulators.scip.models import UTM_30LX, RangeNoise, ScannerModel
from harness.errors import UsageError
from harness.logs import LaserLog, LogError

# The recorded beams may sit this far (a fraction of one step) from the emulated steps, at
# the far end of the sweep, before the geometry counts as one a SCIP device cannot express.
MAX_STEP_SLIP = 0.25
# A SCIP distance is 3 characters of 6 bits (docs/SCIP.md 1.3): mm up to 2**18 - 1.
SCIP_MAX_MM = 262143
# Error codes (1..19) lie below DMIN, so DMIN must stay above them whatever the log says.
MIN_DMIN_MM = 20
# A sweep may exceed the log's median scan period by this factor (the rpm is a whole number)
# before it counts as one a sensor that sends at most one scan per revolution cannot have had.
SWEEP_SLACK = 1.05
STATED = "--sweep-s"


def sweep_s(log: LaserLog) -> float:
    """The replayed scanner's revolution: 60 / its whole-rpm SCAN nearest the log's sweep (the
    scan period when the log has none: `settle_sweep` says so in the log's notes)."""
    wanted = log.sweep_s if log.sweep_s is not None else log.period_s()
    rpm = round(60.0 / wanted)
    if rpm < 1:
        raise LogError(f"{log.source}: a sweep of {wanted:.3f} s is too slow to emulate")
    return 60.0 / rpm


def settle_sweep(log: LaserLog, stated: float | None = None) -> LaserLog:
    """Fix the sweep the replay declares: `stated` (--sweep-s) over what the log says (see its
    readers), over the scan period, which the notes then call a guess. A stated sweep longer
    than the scan period is a usage error; a recorded one falls back to the period, noted."""
    period = log.period_s()
    if stated is not None:
        log.sweep_s, log.sweep_source = stated, STATED
    if log.sweep_s is not None and sweep_s(log) > period * SWEEP_SLACK:
        what = f"a sweep of {sweep_s(log):.4f} s is longer than the log's scan period {period:.4f} s"
        if log.sweep_source == STATED:
            raise UsageError(f"--sweep-s {stated:g}: {what} (a sensor sends at most one scan "
                             "per revolution)")
        log.notes.append(f"{log.sweep_source}: {what}; the scan period taken as the sweep")
        log.sweep_s = None
    if log.sweep_s is None:
        log.sweep_s = period
        log.sweep_source = "the log's scan period (the log says nothing of its sensor's speed; state it with --sweep-s)"
    return log


def pp_table(log: LaserLog) -> dict[str, str]:
    """The PP table of a device that measures the log's beams with the log's sensor's sweep."""
    s = log.scans[0]
    n = len(s.ranges)
    ares = round(2 * math.pi / s.angle_increment)
    if ares < 4:
        raise LogError(f"{log.source}: angle increment {s.angle_increment} rad gives {ares} "
                       "steps per revolution")
    step = 2 * math.pi / ares
    first = round(s.angle_min / step)
    # The quantised steps must land on the recorded beams over the whole sweep.
    slip = abs(first * step - s.angle_min) + (n - 1) * abs(step - s.angle_increment)
    if slip > MAX_STEP_SLIP * step:
        raise LogError(f"{log.source}: beams every {math.degrees(s.angle_increment):.6f} deg "
                       f"from {math.degrees(s.angle_min):.4f} deg do not fit a whole number of "
                       f"steps per revolution ({ares}: off by {slip / step:.2f} step at the end)")
    if n > ares:
        raise LogError(f"{log.source}: {n} beams at {ares} steps per revolution overlap")
    # Real Hokuyos number steps from 0 at the first measurable one when the sweep starts behind
    # the front; AFRT is the front's step.
    amin = max(0, first)
    afrt = amin - first
    amax = amin + n - 1
    dmin = max(MIN_DMIN_MM, round(s.range_min * 1000))
    dmax = min(SCIP_MAX_MM, round(s.range_max * 1000)) if math.isfinite(s.range_max) else SCIP_MAX_MM
    if dmax <= dmin:
        raise LogError(f"{log.source}: range_max {s.range_max} m is not above range_min "
                       f"{s.range_min} m")
    rpm = round(60.0 / sweep_s(log))
    # MODL travels in a SCIP line: printable ASCII without the field terminator ';'.
    stem = "".join(c for c in log.source.stem if c.isascii() and c.isprintable() and c != ";")[:40]
    return {"MODL": f"replay({stem})", "DMIN": str(dmin), "DMAX": str(dmax),
            "ARES": str(ares), "AMIN": str(amin), "AMAX": str(amax), "AFRT": str(afrt),
            "SCAN": str(rpm)}


def scanner_model(log: LaserLog) -> ScannerModel:
    """A custom UTM-30LX-like model with the log's geometry and no range noise (the recorded
    ranges already carry the real device's)."""
    model = ScannerModel.from_pp(pp_table(log), base=UTM_30LX, name="replay")
    # VV says what is replayed (PROD is free text; FIRM must stay one word for urg_library).
    vv = tuple((k, f"replay of {log.scan_topic or 'a log'} at {model.scan_rpm} rpm")
               if k == "PROD" else (k, v) for k, v in model.vv)
    return dataclasses.replace(model, vv=vv, noise=RangeNoise(knee_m=math.inf, sigma_near_m=0.0))


class ScanSchedule:
    """The revolution of the replayed scanner's motor that measures each recorded scan: scan k
    the one nearest k scan periods (the log's median) after the first, at least one after the
    previous scan's. Simulated time runs at the scans, as replays always ran: a dropped scan or a
    late stamp in the log does not stretch it (the estimate is still stamped with the log's time;
    delivering at the recorded stamps instead was measured, docs/METHOD_NOTES.md)."""

    def __init__(self, log: LaserLog) -> None:
        self.sweep_s = sweep_s(log)
        k = np.arange(len(log))
        n = np.rint(k * log.period_s() / self.sweep_s).astype(np.int64)
        self.revolution = np.maximum.accumulate(n - k) + k  # strictly increasing

    def revolutions(self, k: int) -> int:
        """Revolutions from scan k's to scan k + 1's (one past the end of the log)."""
        r = self.revolution
        return int(r[k + 1] - r[k]) if 0 <= k < len(r) - 1 else 1

    def times(self) -> np.ndarray:
        """Each scan's time as replayed, from the first (seconds)."""
        return self.revolution * self.sweep_s


class LogSource:
    """The range source of the replayed scanner: the k-th revolution measured gets the ranges of
    recorded scan k (beam times are ignored: the ranges already are what the device saw).
    Past the end of the log every beam is a no-return."""

    def __init__(self, log: LaserLog) -> None:
        self.ranges = [s.valid_ranges() for s in log.scans]
        self.served = 0  # revolutions measured so far

    @property
    def exhausted(self) -> bool:
        return self.served >= len(self.ranges)

    def cast(self, times: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = self.served
        self.served += 1
        n = len(angles)
        if k >= len(self.ranges):
            return np.full(n, np.inf), np.zeros(n, dtype=bool)
        r = self.ranges[k]
        if len(r) != n:
            raise RuntimeError(f"replay scanner asked for {n} beams, scan {k} has {len(r)}")
        return r, np.zeros(n, dtype=bool)

"""The replayed horizontal scanner: a SCIP device with the log's geometry (its PP table says
ARES, AMIN/AMAX/AFRT, DMIN/DMAX and SCAN as the recording's device would), whose range source
hands out the recorded ranges of scan k for the k-th revolution it measures, with no added noise.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from emulators.scip.models import UTM_30LX, RangeNoise, ScannerModel
from harness.logs import LaserLog, LogError

# The recorded beams may sit this far (a fraction of one step) from the emulated steps, at
# the far end of the sweep, before the geometry counts as one a SCIP device cannot express.
MAX_STEP_SLIP = 0.25
# A SCIP distance is 3 characters of 6 bits (docs/SCIP.md 1.3): mm up to 2**18 - 1.
SCIP_MAX_MM = 262143
# Error codes (1..19) lie below DMIN, so DMIN must stay above them whatever the log says.
MIN_DMIN_MM = 20


def pp_table(log: LaserLog) -> dict[str, str]:
    """The PP table of a device that measures the log's beams at the log's rate."""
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
    rpm = round(60.0 / log.period_s())
    if rpm < 1:
        raise LogError(f"{log.source}: scan period {log.period_s():.3f} s is too slow to emulate")
    # MODL travels in a SCIP line: printable ASCII without the field terminator ';'.
    stem = "".join(c for c in log.source.stem if c.isascii() and c.isprintable() and c != ";")[:40]
    return {"MODL": f"replay({stem})", "DMIN": str(dmin), "DMAX": str(dmax),
            "ARES": str(ares), "AMIN": str(amin), "AMAX": str(amax), "AFRT": str(afrt),
            "SCAN": str(rpm)}


def scanner_model(log: LaserLog) -> ScannerModel:
    """A custom UTM-30LX-like model with the log's geometry and no range noise (the recorded
    ranges already carry the real device's)."""
    model = ScannerModel.from_pp(pp_table(log), base=UTM_30LX, name="replay")
    return dataclasses.replace(model, noise=RangeNoise(knee_m=math.inf, sigma_near_m=0.0))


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

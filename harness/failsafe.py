"""What the vehicle did after a fault, timed from the fault's onset: how soon it held (stopped
over the floor plan) and how soon it landed. A scenario demands a failsafe with the criteria
`hold_within_s` and `land_within_s` (docs/SCENARIOS.md); these are their measurements.

Measured on the true trajectory only, so any navigator's way of failing safe (braking itself,
or leaving it to the autopilot's failsafe) is judged alike.
"""

from __future__ import annotations

import math

import numpy as np

from harness.trajectory import Trajectory

HOLD_SPEED_MPS = 0.15  # horizontal speed below which the vehicle holds
HOLD_FOR_S = 1.0  # ...for at least this long ("reached and held", not touched once)
GROUND_M = 0.05  # above the floor: on the ground
SAMPLE_S = 0.02  # the grid the truth is resampled on (the rig samples at 50 Hz)


def _grid(truth: Trajectory, t0: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(max(t0, float(truth.t[0])), float(truth.t[-1]) + 1e-9, SAMPLE_S)
    xyz, _ = truth.at(t)
    return t, xyz


def hold_after_s(truth: Trajectory, fault_at_s: float | None) -> float:
    """Seconds from the fault until the vehicle's horizontal speed stays below HOLD_SPEED_MPS
    for HOLD_FOR_S (on the ground counts: a vehicle landed in place holds); inf if never."""
    if fault_at_s is None or len(truth) < 2 or truth.t[-1] <= fault_at_s:
        return math.inf
    t, xyz = _grid(truth, fault_at_s)
    if len(t) < 2:
        return math.inf
    speed = np.linalg.norm(np.diff(xyz[:, :2], axis=0), axis=1) / SAMPLE_S
    slow = speed <= HOLD_SPEED_MPS
    need = max(1, round(HOLD_FOR_S / SAMPLE_S))
    run = 0
    for i, s in enumerate(slow):
        run = run + 1 if s else 0
        if run >= need:
            return float(t[i + 1 - need] - fault_at_s)
    return math.inf


def land_after_s(truth: Trajectory, fault_at_s: float | None, landed: bool) -> float:
    """Seconds from the fault until the vehicle touched down for good (on the ground from then
    to the end of the run, and the run ended landed); inf if it never did."""
    if fault_at_s is None or not landed or len(truth) < 2 or truth.t[-1] <= fault_at_s:
        return math.inf
    t, xyz = _grid(truth, fault_at_s)
    up = np.nonzero(xyz[:, 2] > GROUND_M)[0]
    if len(up) == 0:
        return 0.0  # on the ground already when the fault came
    if up[-1] + 1 >= len(t):
        return math.inf
    return float(t[up[-1] + 1] - fault_at_s)

"""Flight metrics: trajectory error, heading error and alpha aliasing, height, tracking.

Trajectory errors are computed with `evo` (the tool the field uses for TUM trajectories): its APE
on the translation part, once in the contract's map frame as sent and once after origin
alignment (the first estimated pose moved onto the first true pose), which holds for any
navigator's choice of frame. Heading and height are planar quantities evo does not separate, so
they are computed here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from evo.core import metrics as evo_metrics
from evo.core import sync
from evo.core.trajectory import PoseTrajectory3D

from harness.trajectory import Trajectory


def paper_mod(a: np.ndarray | float, b: float) -> np.ndarray:
    """The paper's `%` (equation 2): the signed distance from a to the nearest multiple of b,
    in (-b/2, b/2]. The oracle the navigator's own operator is checked against."""
    a = np.asarray(a, dtype=float)
    r = a - b * np.floor(a / b + 0.5)  # in [-b/2, b/2)
    return np.where(r <= -b / 2, r + b, r)


def evo_trajectory(traj: Trajectory) -> PoseTrajectory3D:
    """The trajectory as evo's type."""
    return PoseTrajectory3D(
        positions_xyz=traj.xyz.copy(), orientations_quat_wxyz=traj.quat_wxyz(), timestamps=traj.t
    )


def ate(truth: Trajectory, estimate: Trajectory, align_origin: bool) -> tuple[float, float]:
    """(RMSE, max) of the translation error, estimate against truth, matched by nearest time."""
    if len(truth) < 2 or len(estimate) < 2:
        return math.inf, math.inf
    ref, est = sync.associate_trajectories(evo_trajectory(truth), evo_trajectory(estimate), max_diff=0.05)
    if align_origin:
        est.align_origin(ref)
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    stats = ape.get_all_statistics()
    return float(stats["rmse"]), float(stats["max"])


@dataclass
class Aliasing:
    t: float  # simulated time the heading first sat a multiple of alpha off
    multiple: int  # how many alphas


def heading_errors(
    truth: Trajectory, estimate: Trajectory, align_origin: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Times and heading error (estimate - truth) wrapped to (-pi, pi], at the estimate's times."""
    if len(truth) < 2 or len(estimate) == 0:
        return np.zeros(0), np.zeros(0)
    t = estimate.t[(estimate.t >= truth.t[0]) & (estimate.t <= truth.t[-1])]
    est_yaw = np.interp(t, estimate.t, np.unwrap(estimate.yaw))
    _, true_yaw = truth.at(t)
    err = est_yaw - true_yaw
    if align_origin and len(err):
        err = err - err[0]
    return t, paper_mod(err, 2 * math.pi)


def find_aliasing(t: np.ndarray, err: np.ndarray, alpha: float, hold_s: float = 0.5) -> Aliasing | None:
    """A heading error that sits near a non-zero multiple of alpha for at least `hold_s` is
    aliasing (the rotation between two frames exceeded alpha/2), not noise."""
    if len(err) == 0:
        return None
    k = np.round(err / alpha).astype(int)
    near = np.abs(err - k * alpha) < alpha / 4
    off = (k != 0) & near
    start = None
    for i in range(len(t)):
        if off[i]:
            if start is None or k[i] != k[start]:
                start = i
            if t[i] - t[start] >= hold_s:
                return Aliasing(float(t[start]), int(k[start]))
        else:
            start = None
    return None


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else math.inf


def cross_track(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest segment of a polyline (3-D)."""
    if len(polyline) == 1:
        return np.linalg.norm(points - polyline[0], axis=1)
    a = polyline[:-1][None, :, :]
    b = polyline[1:][None, :, :]
    p = points[:, None, :]
    ab = b - a
    denom = np.maximum(np.sum(ab * ab, axis=2), 1e-12)
    s = np.clip(np.sum((p - a) * ab, axis=2) / denom, 0.0, 1.0)
    closest = a + s[..., None] * ab
    return np.min(np.linalg.norm(p - closest, axis=2), axis=1)


def waypoints_reached(truth: Trajectory, waypoints: np.ndarray, radius: float) -> int:
    """How many waypoints the true path reached, in order."""
    n = 0
    i = 0
    for wp in waypoints:
        d = np.linalg.norm(truth.xyz[i:] - wp, axis=1)
        hit = np.nonzero(d <= radius)[0]
        if len(hit) == 0:
            break
        i += int(hit[0])
        n += 1
    return n


def landing_split(truth: Trajectory, last_wp: np.ndarray, radius: float, margin_m: float = 0.05) -> int:
    """Index of the first sample of the landing leg: after the last time the vehicle was at the
    last waypoint's height (within `margin_m`) once it had reached that waypoint (in plan, within
    `radius`), or at the highest it was from then on if lower (a vehicle flying low: its descent
    is the landing, not everything after an earlier pass at that height somewhere else);
    len(truth) when it never reached the last waypoint."""
    near = np.nonzero(np.linalg.norm(truth.xyz[:, :2] - last_wp[:2], axis=1) <= radius)[0]
    if not len(near):
        return len(truth)
    first = int(near[0])
    z = truth.xyz[first:, 2]
    at_height = np.nonzero(z >= float(last_wp[2]) - margin_m)[0]
    if not len(at_height):
        at_height = np.nonzero(z >= float(np.max(z)) - margin_m)[0]
    return first + int(at_height[-1]) + 1


def waypoint_yaw_errors(truth: Trajectory, waypoints: np.ndarray, yaws: np.ndarray,
                        radius: float) -> np.ndarray:
    """Per waypoint reached (in order), the median |yaw - commanded yaw| over its visit (the
    samples from arriving within `radius` until leaving it), radians. A hold dominates its
    visit, so this is the heading held there; a sign error in the yaw shows as about 2x it."""
    out = []
    i = 0
    for wp, yaw in zip(waypoints, yaws, strict=True):
        d = np.linalg.norm(truth.xyz[i:] - wp, axis=1)
        hit = np.nonzero(d <= radius)[0]
        if len(hit) == 0:
            break
        start = i + int(hit[0])
        left = np.nonzero(d[hit[0]:] > radius)[0]
        end = start + (int(left[0]) if len(left) else len(d) - int(hit[0]))
        err = np.abs(paper_mod(truth.yaw[start:end] - yaw, 2 * math.pi))
        out.append(float(np.median(err)))
        i = start
    return np.array(out)


ANSWER_LOOKBACK_S = 0.5  # an estimate may answer a scan taken up to this long before the latest
DEAD_RECKON_SLACK_S = 0.1  # one step of the navigator's flight (10 Hz on the autopilot's clock)
STAMP_ZERO_N = 40  # the estimates whose offset from their scans sets the navigator clock's zero


def stamp_errors(stamps: np.ndarray, answered: np.ndarray, scan_times: np.ndarray) -> np.ndarray:
    """How far each estimate's own time stamp is from the acquisition time of a scan it could
    answer, seconds.

    The navigator's clock has its own zero (the scanner's timer), so stamps are first moved by
    their offset from the scans they answered (`answered`: the latest scan taken when the
    estimate came, simulated time), the median over the first STAMP_ZERO_N estimates: a clock
    that later jumps is then measured from where it started. Each is then matched with the nearest scan among those it
    could answer (the latest, or one up to ANSWER_LOOKBACK_S older: a late answer is no error),
    so a stamp that jumps (a timer wrap never unwrapped, a clock that jumped) or drifts (a wall
    clock) is. An estimate that answers no scan (dead reckoning while the scanner is silent) is
    listed at its arrival (a time that is no scan's): its stamp is the autopilot sample it was
    reckoned to, which may precede its arrival by up to one flight step (DEAD_RECKON_SLACK_S)."""
    if len(stamps) == 0 or len(scan_times) == 0:
        return np.zeros(0)
    moved = stamps - float(np.median((stamps - answered)[:STAMP_ZERO_N]))
    scans = np.sort(scan_times)
    hi = np.clip(np.searchsorted(scans, answered + 1e-9, side="right") - 1, 0, len(scans) - 1)
    lo = np.minimum(np.searchsorted(scans, answered - ANSWER_LOOKBACK_S, side="left"), hi)
    k = np.searchsorted(scans, moved)
    near = np.full(len(moved), np.inf)
    for cand in (k - 1, k):
        c = np.clip(cand, lo, hi)
        near = np.minimum(near, np.abs(moved - scans[c]))
    reckoned = np.abs(answered - scans[hi]) > 1e-6  # listed at an instant that is no scan's
    late = np.maximum(np.abs(moved - answered) - DEAD_RECKON_SLACK_S, 0.0)
    return np.where(reckoned, late, near)

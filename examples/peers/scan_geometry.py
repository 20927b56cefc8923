"""What the peers compute from scans besides the match: points, the map frame's wall direction,
the height, a coarse turn between scans, and the turn compensation of a sweep.

All of it is plain numpy on one scan's ranges (mm, per step) and the PP geometry, so it is tested
without a device (tests/peers/test_peer_parts.py).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from examples.peers.scip_client import Geometry

MAX_RANGE_M = 30.0  # UTM-30LX
# The wall direction of the first scan (see wall_direction).
WALL_WINDOWS = (31, 61, 121)  # points per line fit (0.25-degree steps: 7.5, 15, 30 degrees)
WALL_MIN_CHORD_M = 0.4
WALL_MAX_SPREAD_M = 0.045
WALL_MAX_GAP_M = 0.3
DESKEW_BASELINE_S = 0.2  # the turn rate for deskewing is measured over this much scan time
HINT_MAX_DEG = 25.0  # the largest scan-to-scan turn rotation_between looks for
HINT_CLIP_M = 0.3  # range differences count up to this (occlusions and translation)
HINT_OVERRIDE_DEG = 3.0  # the hint replaces the constant-velocity turn when they differ more
FLOOR_CONE_DEG = 5.0  # vertical beams this close to straight down measure the height
MOUNT_V_Z_M = 0.05  # CONTRACT.md: the vertical scanner sits 5 cm above the body origin


def valid_returns(ranges_mm: np.ndarray, g: Geometry) -> np.ndarray:
    """Which steps hold a range (error codes are below DMIN)."""
    return (ranges_mm >= g.dmin_mm) & (ranges_mm <= min(g.dmax_mm, MAX_RANGE_M * 1000))


def scan_points(ranges_mm: np.ndarray, angles: np.ndarray, g: Geometry) -> np.ndarray:
    """Valid returns as (N, 2) points in metres, scanner frame, in step order."""
    ok = valid_returns(ranges_mm, g)
    r = ranges_mm[ok] * 1e-3
    a = angles[ok]
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def floor_height(ranges_mm: np.ndarray, angles: np.ndarray, g: Geometry) -> float | None:
    """Height of the body origin above the floor from one vertical scan, or None.

    CONTRACT.md's vertical mount: beam theta points along (sin theta, 0, -cos theta) in the body
    frame, from 0.05 m above the body origin, so theta = 0 is straight down. The median of the
    vertical components within FLOOR_CONE_DEG of straight down ignores tilt and small clutter.
    """
    near = np.abs(angles) <= math.radians(FLOOR_CONE_DEG)
    r = ranges_mm[near]
    ok = (r >= g.dmin_mm) & (r <= g.dmax_mm)
    if ok.sum() < 3:
        return None
    down = r[ok] * 1e-3 * np.cos(angles[near][ok])
    return float(np.median(down)) - MOUNT_V_Z_M


def wall_direction(points: np.ndarray, alpha_deg: float) -> float:
    """The dominant wall direction of one ordered scan, in (-alpha/2, alpha/2] (rad).

    Line fits over windows of consecutive points (several window sizes, so that near and far
    walls both give windows of WALL_MIN_CHORD_M or more) give tangent directions. Straight ones
    (residual spread below WALL_MAX_SPREAD_M, about the UTM-30LX's 30 mm noise; no gap over
    WALL_MAX_GAP_M) vote, weighted by their length, in a 1-degree histogram modulo alpha; the
    peak is refined by a weighted circular mean of the votes within 4 degrees of it.
    """
    alpha = math.radians(alpha_deg)
    thetas, weights = [], []
    for w in WALL_WINDOWS:
        if len(points) < w:
            continue
        idx = np.arange(0, len(points) - w + 1, max(w // 4, 1))[:, None] + np.arange(w)
        win = points[idx]  # (M, w, 2)
        gaps = np.linalg.norm(np.diff(win, axis=1), axis=2).max(axis=1)
        chord = np.linalg.norm(win[:, -1] - win[:, 0], axis=1)
        d = win - win.mean(axis=1, keepdims=True)
        sxx = (d[..., 0] ** 2).mean(1)
        syy = (d[..., 1] ** 2).mean(1)
        sxy = (d[..., 0] * d[..., 1]).mean(1)
        half_tr = (sxx + syy) / 2
        disc = np.sqrt(np.maximum(half_tr**2 - (sxx * syy - sxy * sxy), 0.0))
        spread = np.sqrt(np.maximum(half_tr - disc, 0.0))  # std across the fitted line
        ok = (gaps < WALL_MAX_GAP_M) & (chord >= WALL_MIN_CHORD_M) & (spread < WALL_MAX_SPREAD_M)
        thetas.append(0.5 * np.arctan2(2 * sxy, sxx - syy)[ok])
        weights.append(chord[ok])
    theta = np.concatenate(thetas) if thetas else np.empty(0)
    if len(theta) == 0:
        return 0.0
    weight = np.concatenate(weights)
    phase = np.mod(theta, alpha) * (2 * math.pi / alpha)  # one turn per alpha
    bins = max(int(round(alpha_deg)), 4)
    hist, _ = np.histogram(phase, bins=bins, range=(0, 2 * math.pi), weights=weight)
    smooth = hist + 0.5 * (np.roll(hist, 1) + np.roll(hist, -1))
    peak = (np.argmax(smooth) + 0.5) * 2 * math.pi / bins
    near = np.abs(np.angle(np.exp(1j * (phase - peak)))) < math.radians(4.0) * 2 * math.pi / alpha
    mean = np.angle((weight[near] * np.exp(1j * phase[near])).sum())
    return float(mean * alpha / (2 * math.pi))  # in (-alpha/2, alpha/2]


def rotation_between(prev_mm: np.ndarray, cur_mm: np.ndarray, g: Geometry) -> float | None:
    """The yaw (rad, CCW) from one scan to the next by shifting range profiles, or None.

    A turn by delta moves every bearing by -delta, so cur(theta) = prev(theta + delta) when
    the translation is small. The shift (whole steps, within HINT_MAX_DEG) with the least mean
    clipped range difference wins. It is a coarse guess for the matchers, which refine it.
    """
    max_shift = int(round(math.radians(HINT_MAX_DEG) * g.ares / (2 * math.pi)))
    a = np.where(valid_returns(prev_mm, g), prev_mm * 1e-3, np.nan)
    b = np.where(valid_returns(cur_mm, g), cur_mm * 1e-3, np.nan)
    n = len(a)
    best, best_cost = None, math.inf
    for shift in range(-max_shift, max_shift + 1):
        lo, hi = max(0, -shift), min(n, n - shift)
        d = np.abs(b[lo:hi] - a[lo + shift:hi + shift])
        d = d[np.isfinite(d)]
        if len(d) < n // 3:
            continue
        cost = float(np.minimum(d, HINT_CLIP_M).mean())
        if cost < best_cost:
            best, best_cost = shift, cost
    return None if best is None else best * 2 * math.pi / g.ares


def predicted_motion(delta: np.ndarray, turn_hint: float | None) -> np.ndarray:
    """The constant-velocity motion `delta` (4x4), its turn replaced by `turn_hint` when the two
    disagree by more than HINT_OVERRIDE_DEG (a sudden change of turn rate)."""
    if turn_hint is None:
        return delta
    cv = math.atan2(delta[1, 0], delta[0, 0])
    if abs(math.remainder(turn_hint - cv, 2 * math.pi)) <= math.radians(HINT_OVERRIDE_DEG):
        return delta
    c, s = math.cos(turn_hint), math.sin(turn_hint)
    out = delta.copy()
    out[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    return out


class Deskew:
    """Turn compensation of one sweep with the recent turn rate (constant rate).

    Step k of a sweep is measured (k / ARES) of a revolution after the scan's timestamp (docs/SCIP.md
    2.12: the timestamp is the timer at step 0), so at 90 deg/s a UTM-30LX sweep bends by about
    1.7 degrees. Each point is turned into the scanner frame at the moment the sweep passes the
    front step (AFRT): an undeskewed match lands there too, being the sweep's middle, and the
    harness judges an estimate against the pose at that moment (harness/rig.py). Only the turn is
    compensated, with the rate over DESKEW_BASELINE_S: a rate (or velocity) from consecutive
    estimates is noisy enough that deskewing with it feeds back into the next estimate and
    diverges, and translation bends a sweep by under 2 cm at 1 m/s. The matchers' own deskewing
    stays off: KISS-ICP's assumes a sweep spans the whole time between scans, not so with MD skip.
    """

    def __init__(self, g: Geometry, steps: np.ndarray) -> None:
        self.beam_dt = (steps - g.afrt) / g.ares * (60.0 / g.scan_rpm)  # s after the front step
        self._recent: deque[tuple[int, float]] = deque()  # (stamp_ms, unwrapped yaw)
        self.turn_rate = 0.0  # rad/s

    def apply(self, points: np.ndarray, beam_dt: np.ndarray) -> np.ndarray:
        if self.turn_rate == 0.0:
            return points
        a = self.turn_rate * beam_dt
        c, s = np.cos(a), np.sin(a)
        x, y = points[:, 0], points[:, 1]
        return np.stack([c * x - s * y, s * x + c * y], axis=1)

    def update(self, stamp_ms: int, yaw: float) -> None:
        """Take the turn rate from this estimate's yaw and those of the last baseline."""
        if self._recent:
            last = self._recent[-1][1]
            yaw = last + math.remainder(yaw - last, 2 * math.pi)
        self._recent.append((stamp_ms, yaw))
        while stamp_ms - self._recent[0][0] > DESKEW_BASELINE_S * 1000:
            self._recent.popleft()
        t0, yaw0 = self._recent[0]
        if stamp_ms > t0:
            self.turn_rate = (yaw - yaw0) / ((stamp_ms - t0) / 1000.0)

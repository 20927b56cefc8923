"""What a replay says without a reference: the scans placed at the estimated poses make a map,
and a good estimate makes a crisp one. A point's distance to the map is the distance to the
nearest point of another scan (scipy's cKDTree). Per scan, the median of its points' distances
(the figure is the median over scans, with the 90th percentile, which shows a minority of
misplaced scans); over the map, the fraction of points within CRISP_M of another scan's point
(its crispness). Nearest-point figures see scans that agree with no other; a run of scans that
drifted together agrees with itself, so a double wall from drift shows in the picture first. Also the steps between consecutive scans, which
say whether a log is dense enough to track (many public "corrected" logs keep keyframes only).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from harness.logs import LaserLog
from harness.trajectory import Trajectory

CRISP_M = 0.05
# Beams beyond this are left out of the map (sparse, and the least certain).
MAP_RANGE_M = 20.0
# At most this many map points (beams are thinned evenly to stay under it): seconds, not minutes.
MAX_POINTS = 150_000
# Neighbours looked at for a point of another scan; where all are of the point's own scan, the
# nearest point of the scans of the other parity (every other scan) answers instead.
K = 16
SPARSE_STEP_M, SPARSE_STEP_DEG = 0.3, 10.0


def map_points(log: LaserLog, estimate_rows: dict[int, tuple[float, ...]],
               max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """(M, 2) points of the answered scans at their estimated poses (map frame), and (M,) the
    index of the scan each came from."""
    ks = sorted(estimate_rows)
    if not ks:
        return np.zeros((0, 2)), np.zeros(0, dtype=int)
    s0 = log.scans[0]
    n = len(s0.ranges)
    stride = max(1, math.ceil(len(ks) * n / max_points))
    beams = np.arange(0, n, stride)
    ang = s0.angle_min + beams * s0.angle_increment
    c, s = np.cos(ang), np.sin(ang)
    pts, lab = [], []
    for k in ks:
        r = log.scans[k].valid_ranges()[beams]
        ok = np.isfinite(r) & (r <= MAP_RANGE_M)
        _, x, y, _z, yaw = estimate_rows[k]
        px, py = r[ok] * c[ok], r[ok] * s[ok]
        cy, sy = math.cos(yaw), math.sin(yaw)
        pts.append(np.column_stack([x + cy * px - sy * py, y + sy * px + cy * py]))
        lab.append(np.full(int(ok.sum()), k))
    return np.vstack(pts), np.concatenate(lab)


def map_quality(points: np.ndarray, labels: np.ndarray) -> dict[str, float]:
    """Median over scans of each scan's median point-to-map distance (m), its 90th percentile,
    and the map's crispness (fraction of points within CRISP_M of another scan's point)."""
    if len(np.unique(labels)) < 2:
        return {"map_median_m": math.nan, "map_p90_m": math.nan, "map_crisp": math.nan}
    tree = cKDTree(points)
    dist, idx = tree.query(points, k=min(K, len(points)))
    other = labels[idx] != labels[:, None]
    d = dist[np.arange(len(points)), np.argmax(other, axis=1)]
    lost = ~other.any(axis=1)
    if lost.any():
        parity = labels % 2
        for p in (0, 1):
            here = lost & (parity == p)
            there = parity != p
            if here.any() and there.any():
                d[here] = cKDTree(points[there]).query(points[here])[0]
    order = np.argsort(labels, kind="stable")
    ls, ds = labels[order], d[order]
    cuts = np.flatnonzero(np.diff(ls)) + 1
    per_scan = np.array([np.median(g) for g in np.split(ds, cuts)])
    return {"map_median_m": float(np.median(per_scan)), "map_p90_m": float(np.percentile(per_scan, 90)),
            "map_crisp": float(np.mean(d <= CRISP_M))}


def median_steps(traj: Trajectory, times: np.ndarray) -> tuple[float, float]:
    """Median translation (m) and rotation (deg) between consecutive scans, with `traj`
    interpolated at the scans' `times` (inside its span only)."""
    if len(traj) < 2:
        return math.nan, math.nan
    t = times[(times >= traj.t[0]) & (times <= traj.t[-1])]
    if len(t) < 2:
        return math.nan, math.nan
    xyz, yaw = traj.at(t)
    step = np.hypot(np.diff(xyz[:, 0]), np.diff(xyz[:, 1]))
    turn = np.abs(np.remainder(np.diff(yaw) + math.pi, 2 * math.pi) - math.pi)
    return float(np.median(step)), math.degrees(float(np.median(turn)))


def sparse_warning(step_m: float, step_deg: float, source: str) -> str | None:
    """The warning for a log whose median step between scans is too large to track, or None."""
    if not (step_m > SPARSE_STEP_M or step_deg > SPARSE_STEP_DEG):
        return None
    return (f"sparse log: the median step between consecutive scans is {step_m:.2f} m and "
            f"{step_deg:.1f} deg (from the {source}), over {SPARSE_STEP_M:g} m or "
            f"{SPARSE_STEP_DEG:g} deg: scan matching between keyframes this far apart is not "
            "what the navigator does in flight")

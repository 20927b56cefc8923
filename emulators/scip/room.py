"""The built-in range source: a rectangular 2-D room with a couple of boxes, ray-cast in numpy.

It lets `python -m emulators.scip` produce plausible scans with no harness world. Any object with
the same `cast(times, angles)` method (the `RangeSource` protocol) can replace it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

Pose = tuple[float, float, float]  # x, y (m), yaw (rad, CCW from +x), in the room's ENU frame
# Vectorized pose: times (N,) -> (N, 3) rows of x, y, yaw (like harness.raycast's pose_at).
PoseFn = Callable[[np.ndarray], np.ndarray]


class RangeSource(Protocol):
    """What the device asks for ranges: per-beam acquisition times (simulated s) and beam angles
    (rad, scanner frame, CCW, 0 = front). Returns range in m (np.inf: no return) and a weak flag."""

    def cast(self, times: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


def _box(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float, float, float]]:
    return [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]


# A 10 m x 8 m room with two boxes, so a scan shows walls, corners and occlusion edges.
DEFAULT_SEGMENTS = np.array(
    _box(0.0, 0.0, 10.0, 8.0) + _box(6.5, 5.0, 7.5, 6.0) + _box(2.0, 1.0, 2.6, 2.2),
    dtype=float,
)
DEFAULT_POSE: Pose = (4.0, 4.0, 0.0)


class DefaultRoom:
    """Walls as 2-D segments; the scanner sits at `pose`, or moves along `pose_at(times)` (each
    beam cast from where the scanner is at that beam's time, so a turning scan bends)."""

    def __init__(
        self,
        pose: Pose = DEFAULT_POSE,
        *,
        pose_at: PoseFn | None = None,
        segments: np.ndarray | None = None,
    ) -> None:
        self.pose = pose
        self.pose_at = pose_at
        self.segments = DEFAULT_SEGMENTS if segments is None else np.asarray(segments, float)

    def cast(self, times: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        times = np.asarray(times, dtype=float)
        angles = np.asarray(angles, dtype=float)
        if self.pose_at is None:
            x, y, yaw = (np.full(angles.shape, v) for v in self.pose)
        else:
            poses = np.asarray(self.pose_at(times), dtype=float).reshape(-1, 3)
            x, y, yaw = poses[:, 0], poses[:, 1], poses[:, 2]
        return cast_segments(np.stack([x, y], axis=1), yaw + angles, self.segments), np.zeros(
            angles.shape, dtype=bool
        )


def cast_segments(origins: np.ndarray, headings: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance along each ray (origin (M,2), heading (M,)) to the nearest segment (N,4); inf if
    none. Solves o + t*d = a + u*(b - a) for every ray and segment at once."""
    d = np.stack([np.cos(headings), np.sin(headings)], axis=1)[:, None, :]  # (M,1,2)
    a = segments[None, :, 0:2]
    e = segments[None, :, 2:4] - segments[None, :, 0:2]  # (1,N,2)
    ao = a - origins[:, None, :]  # (M,N,2)
    denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ao[..., 0] * e[..., 1] - ao[..., 1] * e[..., 0]) / denom
        u = (ao[..., 0] * d[..., 1] - ao[..., 1] * d[..., 0]) / denom
    hit = (np.abs(denom) > 1e-12) & (t > 1e-9) & (u >= 0.0) & (u <= 1.0)
    t = np.where(hit, t, np.inf)
    return t.min(axis=1)

"""The map the report's picture draws: some of the horizontal scans, each placed at the estimate
that answered it (the picture only: nothing is scored on it)."""

from __future__ import annotations

import math

import numpy as np

# Every n-th scan and every m-th beam of it.
SCAN_EVERY, BEAM_EVERY = 8, 3


class ScanMap:
    """Scans kept in the scanner's frame until their estimate comes, then in the map frame."""

    def __init__(self) -> None:
        self._waiting: np.ndarray | None = None  # (K, 2) scanner-frame points of the last kept scan
        self._points: list[np.ndarray] = []

    def scan(self, count: int, ranges: np.ndarray, angles: np.ndarray) -> None:
        """The `count`-th horizontal scan's ranges (m, inf for none) at `angles` (rad)."""
        if count % SCAN_EVERY:
            return
        ok = np.isfinite(ranges)[::BEAM_EVERY]
        r, a = ranges[::BEAM_EVERY][ok], angles[::BEAM_EVERY][ok]
        self._waiting = np.column_stack([r * np.cos(a), r * np.sin(a)])

    def estimate(self, x: float, y: float, yaw: float) -> None:
        """The navigator's estimate (map frame) that answers the last scan."""
        p = self._waiting
        if p is None:
            return
        c, s = math.cos(yaw), math.sin(yaw)
        self._points.append(np.column_stack([x + c * p[:, 0] - s * p[:, 1],
                                             y + s * p[:, 0] + c * p[:, 1]]))
        self._waiting = None

    def points(self) -> np.ndarray:
        """Every placed point, (M, 2) in the map frame."""
        return np.vstack(self._points) if self._points else np.zeros((0, 2))

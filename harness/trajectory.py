"""Timed planar-heading trajectories (t, x, y, z, yaw) and their TUM files.

TUM is the format `evo` reads: `timestamp tx ty tz qx qy qz qw` per line. The vehicle's roll and
pitch are not part of what the method estimates, so quaternions carry yaw only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Trajectory:
    t: np.ndarray  # (N,) seconds
    xyz: np.ndarray  # (N, 3) metres
    yaw: np.ndarray  # (N,) radians, counter-clockwise

    @classmethod
    def empty(cls) -> Trajectory:
        return cls(np.zeros(0), np.zeros((0, 3)), np.zeros(0))

    @classmethod
    def from_rows(cls, rows: list[tuple[float, float, float, float, float]]) -> Trajectory:
        if not rows:
            return cls.empty()
        a = np.asarray(rows, dtype=float)
        return cls(a[:, 0].copy(), a[:, 1:4].copy(), a[:, 4].copy())

    def __len__(self) -> int:
        return len(self.t)

    def quat_wxyz(self) -> np.ndarray:
        half = self.yaw / 2.0
        q = np.zeros((len(self), 4))
        q[:, 0] = np.cos(half)
        q[:, 3] = np.sin(half)
        return q

    def write_tum(self, path: str | Path) -> None:
        q = self.quat_wxyz()
        with open(path, "w") as f:
            for i in range(len(self)):
                x, y, z = self.xyz[i]
                w, qx, qy, qz = q[i]
                f.write(
                    f"{self.t[i]:.6f} {x:.6f} {y:.6f} {z:.6f} {qx:.9f} {qy:.9f} {qz:.9f} {w:.9f}\n"
                )

    @classmethod
    def read_tum(cls, path: str | Path) -> Trajectory:
        rows = []
        with open(path) as f:
            for n, line in enumerate(f, 1):
                line = line.strip()
                if not line or line.startswith("#"):
                    continue
                parts = line.split()
                if len(parts) != 8:
                    raise ValueError(f"{path}:{n}: expected 8 TUM fields, found {len(parts)}")
                t, x, y, z, qx, qy, qz, qw = map(float, parts)
                yaw = np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
                rows.append((t, x, y, z, yaw))
        return cls.from_rows(rows)

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and yaw interpolated at times `t` (yaw through its unwrapped form)."""
        xyz = np.column_stack([np.interp(t, self.t, self.xyz[:, k]) for k in range(3)])
        yaw = np.interp(t, self.t, np.unwrap(self.yaw))
        return xyz, yaw

    def path_length(self) -> float:
        if len(self) < 2:
            return 0.0
        return float(np.sum(np.linalg.norm(np.diff(self.xyz, axis=0), axis=1)))

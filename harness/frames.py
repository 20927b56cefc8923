"""Frames: rotations (R = Rz(yaw) Ry(pitch) Rx(roll)), scanner mounts, world <-> map frame.

World is ENU (docs/METHOD.md section 4). The navigator's map frame (CONTRACT.md) has its origin at
the start position on the floor and its x axis along the multiple of alpha nearest to the initial
heading: yaw0_grid = alpha * round(yaw0 / alpha). Pure geometry: nothing here knows a scenario.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def rpy_matrices(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Rotation matrices Rz(yaw) Ry(pitch) Rx(roll), radians, shape (..., 3, 3)."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    r = np.empty(np.broadcast(cr, cp, cy).shape + (3, 3))
    r[..., 0, 0] = cy * cp
    r[..., 0, 1] = cy * sp * sr - sy * cr
    r[..., 0, 2] = cy * sp * cr + sy * sr
    r[..., 1, 0] = sy * cp
    r[..., 1, 1] = sy * sp * sr + cy * cr
    r[..., 1, 2] = sy * sp * cr - cy * sr
    r[..., 2, 0] = -sp
    r[..., 2, 1] = cp * sr
    r[..., 2, 2] = cp * cr
    return r


@dataclass(frozen=True)
class Mount:
    """A scanner's place on the airframe (body FLU): position in metres, roll/pitch/yaw in degrees.

    R = Rz(yaw) Ry(pitch) Rx(roll) takes scanner-frame vectors into the body frame; the beam of
    angle theta points along (cos theta, sin theta, 0) in the scanner frame.
    """

    position: tuple[float, float, float] = (0.0, 0.0, 0.10)
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def rotation(self) -> np.ndarray:
        """The 3x3 rotation body <- scanner."""
        r, p, y = (math.radians(v) for v in self.rpy_deg)
        return rpy_matrices(np.float64(r), np.float64(p), np.float64(y))


MOUNT_H = Mount((0.0, 0.0, 0.10), (0.0, 0.0, 0.0))  # CONTRACT.md: horizontal UTM-30LX
MOUNT_V = Mount((0.0, 0.0, 0.05), (90.0, 90.0, 0.0))  # CONTRACT.md: vertical URG-04LX


def grid_yaw(yaw0_rad: float, alpha_deg: float) -> float:
    """The multiple of alpha nearest to `yaw0_rad`: the map frame's x direction in the world."""
    alpha = math.radians(alpha_deg)
    return alpha * round(yaw0_rad / alpha)


@dataclass(frozen=True)
class MapFrame:
    """The navigator's map frame in the world: origin (x0, y0, z0) and yaw of its x axis."""

    x0: float
    y0: float
    z0: float
    yaw_rad: float

    @staticmethod
    def from_start(x: float, y: float, floor_m: float, yaw0_rad: float,
                   alpha_deg: float) -> MapFrame:
        """The contract's map frame for a start pose (x, y, heading) on the floor."""
        return MapFrame(x, y, floor_m, grid_yaw(yaw0_rad, alpha_deg))

    def world_to_map(self, xyz: np.ndarray) -> np.ndarray:
        """Points (..., 3) from world ENU into the map frame."""
        xyz = np.asarray(xyz, dtype=float)
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        dx, dy = xyz[..., 0] - self.x0, xyz[..., 1] - self.y0
        return np.stack([c * dx + s * dy, -s * dx + c * dy, xyz[..., 2] - self.z0], axis=-1)

    def pose_world_to_map(self, x: float, y: float, z: float,
                          yaw: float) -> tuple[float, float, float, float]:
        """One world pose (position, heading) in the map frame on plain floats: the operations
        of `world_to_map` and `yaw_world_to_map` in their order (the truth sampler's, 50 Hz)."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        dx, dy = x - self.x0, y - self.y0
        a = yaw - self.yaw_rad
        return (c * dx + s * dy, -s * dx + c * dy, z - self.z0,
                math.pi - (math.pi - a) % (2 * math.pi))  # wrap_pi: Python's % is np.mod's

    def map_to_world(self, xyz: np.ndarray) -> np.ndarray:
        """Points (..., 3) from the map frame into world ENU."""
        xyz = np.asarray(xyz, dtype=float)
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        mx, my = xyz[..., 0], xyz[..., 1]
        return np.stack([self.x0 + c * mx - s * my, self.y0 + s * mx + c * my,
                         xyz[..., 2] + self.z0], axis=-1)

    def yaw_world_to_map(self, yaw_rad: np.ndarray | float) -> np.ndarray | float:
        """A world heading as a map heading, wrapped to (-pi, pi]."""
        return wrap_pi(np.asarray(yaw_rad) - self.yaw_rad)

    def yaw_map_to_world(self, yaw_rad: np.ndarray | float) -> np.ndarray | float:
        """A map heading as a world heading, wrapped to (-pi, pi]."""
        return wrap_pi(np.asarray(yaw_rad) + self.yaw_rad)


def wrap_pi(a: np.ndarray | float) -> np.ndarray | float:
    """Angles wrapped to (-pi, pi]."""
    w = np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)
    return float(w) if np.ndim(w) == 0 else w


def vpe_to_map(x: float, y: float, z: float, yaw: float) -> tuple[float, float, float, float]:
    """A VISION_POSITION_ESTIMATE's pose (the map frame as NED-style axes at the MAVLink
    boundary, CONTRACT.md) back in the map frame: x, -y, -z, -yaw."""
    return x, -y, -z, -yaw

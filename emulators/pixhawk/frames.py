"""The one conversion between the harness's ENU world and MAVLink's NED (docs/METHOD.md section 4).

x_ned = y_enu, y_ned = x_enu, z_ned = -z_enu, yaw_ned = pi/2 - yaw_enu. Body axes go from FLU to
FRD: roll keeps its sign, pitch and yaw rates flip (a positive FLU pitch is nose down, a positive
FRD pitch nose up). Every other module of the stub calls these and nothing else.
"""

from __future__ import annotations

import math

import numpy as np

from emulators.pixhawk.vehicle import wrap_pi


def enu_to_ned(v: np.ndarray | tuple[float, float, float]) -> np.ndarray:
    """A position, velocity or acceleration vector, ENU -> NED (the map is its own inverse)."""
    return np.array([float(v[1]), float(v[0]), -float(v[2])])


ned_to_enu = enu_to_ned


def yaw_enu_to_ned(yaw: float) -> float:
    return wrap_pi(math.pi / 2 - yaw)


yaw_ned_to_enu = yaw_enu_to_ned


def attitude_flu_to_frd(roll: float, pitch: float, yaw_enu: float) -> tuple[float, float, float]:
    """Euler angles of the body FLU in ENU -> body FRD in NED."""
    return roll, -pitch, yaw_enu_to_ned(yaw_enu)


def rates_flu_to_frd(rates: np.ndarray) -> np.ndarray:
    return np.array([rates[0], -rates[1], -rates[2]])


def rot_z(angle: float, v: np.ndarray) -> np.ndarray:
    """Rotate the horizontal part of `v` by `angle` about the vertical (NED: clockwise seen
    from above, which is how a NED yaw turns)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def euler_to_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """w, x, y, z of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def quat_to_yaw(q: tuple[float, float, float, float] | list[float]) -> float:
    w, x, y, z = (float(a) for a in q)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

"""PX4-like multicopter position control: setpoints -> acceleration, vertical velocity, yaw.

Everything here is in the local NED frame of the *estimate* (what the autopilot believes), and
acts on the estimated state, like PX4's mc_pos_control on EKF2's output. The stub rotates the
result into the true frame before it reaches the plant.

Per horizontal axis, as PX4's PositionControl: a position error gives a velocity setpoint
(`MPC_XY_P`, plus any velocity feed-forward), limited to `MPC_XY_CRUISE` for position setpoints;
the velocity error gives acceleration through a PI (`MPC_XY_VEL_P_ACC`, `MPC_XY_VEL_I_ACC`,
anti-windup, held at zero while landed) plus any acceleration feed-forward, limited to
`MPC_ACC_HOR` and the tilt `MPC_TILTMAX_AIR`. A pure acceleration setpoint passes through
unchanged: the navigator's own controller already shaped it, and the inner loop's tilt limit
still applies. Vertically a position error gives a velocity (`MPC_Z_P`) limited by
`MPC_Z_VEL_MAX_UP/DN`, and the plant's vertical loop tracks it; a vertical acceleration
setpoint (MAVSDK's `set_acceleration_ned`) goes to the plant directly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from emulators.pixhawk.params import ParamTable
from emulators.pixhawk.vehicle import G

# SET_POSITION_TARGET_LOCAL_NED type_mask bits: a set bit means "ignore this field".
IGNORE_PX, IGNORE_PY, IGNORE_PZ = 1, 2, 4
IGNORE_VX, IGNORE_VY, IGNORE_VZ = 8, 16, 32
IGNORE_AX, IGNORE_AY, IGNORE_AZ = 64, 128, 256
FORCE_SET = 512
IGNORE_YAW, IGNORE_YAW_RATE = 1024, 2048


@dataclass
class Setpoint:
    """One trajectory setpoint, NaN where a field is not used (NED, estimate frame)."""

    pos: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    vel: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    acc: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    yaw: float = math.nan
    yaw_rate: float = math.nan

    @classmethod
    def from_local_ned(cls, m: object) -> Setpoint:
        """From a SET_POSITION_TARGET_LOCAL_NED (any type_mask MAVSDK or the navigator sends)."""
        tm = int(m.type_mask)  # type: ignore[attr-defined]

        def pick(bits: tuple[int, int, int], vals: tuple[float, float, float]) -> np.ndarray:
            return np.array([math.nan if tm & b else float(v) for b, v in zip(bits, vals, strict=True)])

        sp = cls(
            pick((IGNORE_PX, IGNORE_PY, IGNORE_PZ), (m.x, m.y, m.z)),  # type: ignore[attr-defined]
            pick((IGNORE_VX, IGNORE_VY, IGNORE_VZ), (m.vx, m.vy, m.vz)),  # type: ignore[attr-defined]
            pick((IGNORE_AX, IGNORE_AY, IGNORE_AZ), (m.afx, m.afy, m.afz)),  # type: ignore[attr-defined]
            math.nan if tm & IGNORE_YAW else float(m.yaw),  # type: ignore[attr-defined]
            math.nan if tm & IGNORE_YAW_RATE else float(m.yaw_rate),  # type: ignore[attr-defined]
        )
        return sp

    @classmethod
    def hold(cls, pos: np.ndarray, yaw: float) -> Setpoint:
        return cls(pos=np.array(pos, float), vel=np.full(3, np.nan), yaw=yaw)


@dataclass
class ControlOutput:
    """For the plant, still in the estimate's NED frame."""

    acc_xy: np.ndarray  # (2,) north, east
    vz: float | None  # NED down velocity
    az: float | None  # NED down acceleration (when the setpoint gave one and no vz/z)
    yaw: float  # NED


class PositionController:
    def __init__(self, params: ParamTable) -> None:
        self.params = params
        self._vel_int = np.zeros(2)
        self._yaw_sp: float | None = None

    def reset(self) -> None:
        self._vel_int[:] = 0.0
        self._yaw_sp = None

    def reset_integral(self) -> None:
        """While landed the vehicle cannot move sideways; PX4 keeps the integrator at zero then,
        or it would wind up and throw the vehicle at lift-off."""
        self._vel_int[:] = 0.0

    def update(self, sp: Setpoint, pos: Sequence[float], vel: Sequence[float], yaw: float,
               dt: float) -> ControlOutput:
        P = self.params
        # --- horizontal ---
        # Per component on plain floats: the operations of the 2-vector form, in its order
        # (hypot stays numpy's, which need not round as math.hypot does).
        spx, spy = float(sp.pos[0]), float(sp.pos[1])
        svx, svy = float(sp.vel[0]), float(sp.vel[1])
        sax, say = float(sp.acc[0]), float(sp.acc[1])
        has_pos = not (math.isnan(spx) or math.isnan(spy))
        has_vel = not (math.isnan(svx) or math.isnan(svy))
        has_acc = not (math.isnan(sax) or math.isnan(say))
        ffx, ffy = (sax, say) if has_acc else (0.0, 0.0)
        if has_pos or has_vel:
            vx_sp = vy_sp = 0.0
            if has_pos:
                kp = float(P["MPC_XY_P"])
                vx_sp, vy_sp = kp * (spx - float(pos[0])), kp * (spy - float(pos[1]))
                cruise = float(P["MPC_XY_CRUISE"])
                n = float(np.hypot(vx_sp, vy_sp))
                if n > cruise:
                    f = cruise / n
                    vx_sp, vy_sp = vx_sp * f, vy_sp * f
            if has_vel:
                vx_sp, vy_sp = vx_sp + svx, vy_sp + svy
            vmax = float(P["MPC_XY_VEL_MAX"])
            n = float(np.hypot(vx_sp, vy_sp))
            if n > vmax:
                f = vmax / n
                vx_sp, vy_sp = vx_sp * f, vy_sp * f
            ex, ey = vx_sp - float(vel[0]), vy_sp - float(vel[1])
            # No D term: on a noise-free estimate PX4's small MPC_XY_VEL_D_ACC changes nothing
            # a test can see, and differentiating setpoint steps would only kick the tilt.
            kpa, kia = float(P["MPC_XY_VEL_P_ACC"]), float(P["MPC_XY_VEL_I_ACC"])
            ix, iy = float(self._vel_int[0]), float(self._vel_int[1])
            accx = kpa * ex + kia * ix + ffx
            accy = kpa * ey + kia * iy + ffy
            amax = min(float(P["MPC_ACC_HOR"]),
                       G * math.tan(math.radians(float(P["MPC_TILTMAX_AIR"]))))
            n = float(np.hypot(accx, accy))
            if n > amax:
                f = amax / n
                accx, accy = accx * f, accy * f  # saturated: stop integrating (anti-windup)
            else:
                self._vel_int[0] = ix + ex * dt
                self._vel_int[1] = iy + ey * dt
            acc = np.array([accx, accy])
        else:
            acc = np.array([ffx, ffy])
            self._vel_int[:] = 0.0
        # --- vertical ---
        vz: float | None = None
        az: float | None = None
        if not math.isnan(sp.pos[2]):
            vz = float(P["MPC_Z_P"]) * (sp.pos[2] - pos[2])
            if not math.isnan(sp.vel[2]):
                vz += sp.vel[2]
        elif not math.isnan(sp.vel[2]):
            vz = float(sp.vel[2])
        elif not math.isnan(sp.acc[2]):
            az = float(sp.acc[2])
        else:
            vz = 0.0
        if vz is not None:
            lo, hi = -float(P["MPC_Z_VEL_MAX_UP"]), float(P["MPC_Z_VEL_MAX_DN"])
            vz = float(lo if vz < lo else hi if vz > hi else vz)  # np.clip of a scalar
        # --- yaw ---
        if not math.isnan(sp.yaw):
            self._yaw_sp = sp.yaw
        elif not math.isnan(sp.yaw_rate):
            base = yaw if self._yaw_sp is None else self._yaw_sp
            self._yaw_sp = base + sp.yaw_rate * dt
        elif self._yaw_sp is None:
            self._yaw_sp = yaw
        return ControlOutput(acc, vz, az, self._yaw_sp)

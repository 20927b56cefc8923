"""The parameter table and PX4's PARAM protocol encoding.

PX4 sends integer parameters bytewise: the int32's four bytes travel in the float field of
PARAM_VALUE / PARAM_SET (MAVSDK decodes that because the autopilot is PX4, docs/MAVLINK.md 4.7).
Only parameters some behaviour of the stub reads are listed, with PX4's defaults and units.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterator
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

INT32 = mavlink.MAV_PARAM_TYPE_INT32
REAL32 = mavlink.MAV_PARAM_TYPE_REAL32


@dataclass
class Param:
    name: str
    value: float | int
    type: int  # MAV_PARAM_TYPE_INT32 or REAL32


# name: (default, type). Comments say which behaviour reads each one.
DEFAULTS: dict[str, tuple[float | int, int]] = {
    "SYS_FAILURE_EN": (0, INT32),  # gates MAV_CMD_INJECT_FAILURE (PX4 default 0)
    "SYS_AUTOSTART": (4001, INT32),  # generic quadrotor x: cosmetic, clients read it
    "MAV_SYS_ID": (1, INT32),
    "COM_OF_LOSS_T": (1.0, REAL32),  # s, offboard setpoints older than this are lost
    "COM_OBL_RC_ACT": (0, INT32),  # offboard-loss action: 4 land, others hold (no RC here)
    "COM_POS_FS_DELAY": (1, INT32),  # s, position loss in flight before the failsafe acts
    "COM_DISARM_LAND": (2.0, REAL32),  # s, auto-disarm after landing (<= 0 off)
    "COM_DISARM_PRFLT": (10.0, REAL32),  # s, auto-disarm when armed but never taken off
    "MIS_TAKEOFF_ALT": (2.5, REAL32),  # m, NAV_TAKEOFF height above home
    "RTL_RETURN_ALT": (30.0, REAL32),  # m, only read by clients here
    "MPC_XY_CRUISE": (5.0, REAL32),  # m/s, position-setpoint speed limit
    "MPC_XY_VEL_MAX": (12.0, REAL32),  # m/s
    "MPC_XY_P": (0.95, REAL32),  # position gain (1/s)
    "MPC_XY_VEL_P_ACC": (1.8, REAL32),  # velocity gains (acceleration per m/s)
    "MPC_XY_VEL_I_ACC": (0.4, REAL32),
    "MPC_XY_VEL_D_ACC": (0.2, REAL32),  # listed for clients; no D term on a noise-free estimate
    "MPC_Z_P": (1.0, REAL32),
    "MPC_Z_VEL_MAX_UP": (3.0, REAL32),  # m/s
    "MPC_Z_VEL_MAX_DN": (1.5, REAL32),  # m/s
    "MPC_ACC_HOR": (3.0, REAL32),  # m/s^2 horizontal acceleration limit
    "MPC_TILTMAX_AIR": (45.0, REAL32),  # deg, limits position/velocity control's tilt
    "MPC_TKO_SPEED": (1.5, REAL32),  # m/s takeoff climb
    "MPC_LAND_SPEED": (0.7, REAL32),  # m/s landing descent
    "EKF2_EV_CTRL": (15, INT32),  # bits: 1 horizontal pos, 2 vertical pos, 4 vel, 8 yaw
    "EKF2_HGT_REF": (3, INT32),  # 3 = vision height reference (what an indoor setup uses)
}


def encode_value(p: Param) -> float:
    """The float that travels on the wire for `p` (bytewise for integers, as PX4 does)."""
    if p.type == INT32:
        return struct.unpack("<f", struct.pack("<i", int(p.value)))[0]
    return float(p.value)


def decode_value(value: float, ptype: int) -> float | int:
    """The value a PARAM_SET carries, read as PX4 reads it."""
    if ptype in (INT32, mavlink.MAV_PARAM_TYPE_UINT32, mavlink.MAV_PARAM_TYPE_INT16,
                 mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_UINT8,
                 mavlink.MAV_PARAM_TYPE_UINT16):
        return struct.unpack("<i", struct.pack("<f", value))[0]
    return float(value)


class ParamTable:
    """The parameters, in a fixed order (indices are stable for a run)."""

    def __init__(self, overrides: dict[str, float | int] | None = None) -> None:
        self._params: list[Param] = [Param(n, v, t) for n, (v, t) in DEFAULTS.items()]
        self._index = {p.name: i for i, p in enumerate(self._params)}
        for name, value in (overrides or {}).items():
            if name not in self._index:
                raise KeyError(f"parameter {name!r}: not in the stub's table")
            self.set(name, value)

    def __len__(self) -> int:
        return len(self._params)

    def __getitem__(self, name: str) -> float | int:
        return self._params[self._index[name]].value

    def get(self, name: str) -> Param | None:
        i = self._index.get(name)
        return None if i is None else self._params[i]

    def index_of(self, name: str) -> int:
        return self._index[name]

    def at(self, index: int) -> Param | None:
        return self._params[index] if 0 <= index < len(self._params) else None

    def set(self, name: str, value: float | int) -> Param | None:
        """Set by name; integers are rounded. Returns the parameter, None if unknown or NaN."""
        p = self.get(name)
        if p is None or (isinstance(value, float) and math.isnan(value)):
            return None
        p.value = int(round(value)) if p.type == INT32 else float(value)
        return p

    def __iter__(self) -> Iterator[Param]:
        return iter(self._params)

"""MAV_CMD_INJECT_FAILURE as PX4's failure injection does it, gated by SYS_FAILURE_EN.

Every accepted unit/type has a real effect:
- VIO off / stuck / delayed: the estimator ignores, freezes or delays vision (`estimator.py`), so
  the local position goes stale and the failsafes act on it;
- gyro / accel off, stuck, garbage: the attitude, rates and IMU the stub *reports* freeze or turn
  to seeded noise, and the sensor's SYS_STATUS health bit drops. The plant keeps flying on its
  true state: the stub models what the companion sees, not an EKF diverging on bad data;
- mavlink_signal off: every link goes silent both ways (only COMMAND_LONG, so that a later
  INJECT_FAILURE ... OK can revive it, is still read);
- motor off: instance N (1-based) stops, 0 stops all; thrust falls accordingly.
Anything else is UNSUPPORTED, as PX4 answers for failures it cannot simulate.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from emulators.pixhawk.estimator import VisionEstimator
from emulators.pixhawk.params import ParamTable
from emulators.pixhawk.vehicle import Vehicle

M = mavlink
UNIT_NAMES = {
    M.FAILURE_UNIT_SENSOR_GYRO: "gyro",
    M.FAILURE_UNIT_SENSOR_ACCEL: "accel",
    M.FAILURE_UNIT_SENSOR_VIO: "vio",
    M.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL: "mavlink_signal",
    M.FAILURE_UNIT_SYSTEM_MOTOR: "motor",
}
TYPE_NAMES = {
    M.FAILURE_TYPE_OK: "ok", M.FAILURE_TYPE_OFF: "off", M.FAILURE_TYPE_STUCK: "stuck",
    M.FAILURE_TYPE_GARBAGE: "garbage", M.FAILURE_TYPE_WRONG: "wrong", M.FAILURE_TYPE_SLOW: "slow",
    M.FAILURE_TYPE_DELAYED: "delayed", M.FAILURE_TYPE_INTERMITTENT: "intermittent",
}
SUPPORTED = {
    "gyro": {"ok", "off", "stuck", "garbage"},
    "accel": {"ok", "off", "stuck", "garbage"},
    "vio": {"ok", "off", "stuck", "delayed"},
    "mavlink_signal": {"ok", "off"},
    "motor": {"ok", "off"},
}
GARBAGE_ANGLE_STD = 0.5  # rad: enough that any consumer of the attitude notices
GARBAGE_RATE_STD = 5.0  # rad/s
GARBAGE_ACC_STD = 20.0  # m/s^2


class FailureState:
    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed + 7919)  # own stream: telemetry never moves physics
        self.active: dict[str, str] = {}
        self._stuck_att: tuple[float, float, float, list[float]] | None = None
        self._stuck_imu: tuple[list[float], list[float]] | None = None

    def get(self, unit: str) -> str | None:
        return self.active.get(unit)

    @property
    def mavlink_off(self) -> bool:
        return self.active.get("mavlink_signal") == "off"

    def corrupt_attitude(self, roll: float, pitch: float, yaw: float,
                         rates: list[float]) -> tuple[float, float, float, list[float]]:
        if not self.active:  # no failure (200 messages a second): what the last line gives
            self._stuck_att = None
            return roll, pitch, yaw, rates
        kinds = {self.active.get("gyro"), self.active.get("accel")}
        if "garbage" in kinds:
            n = self.rng.normal(0.0, GARBAGE_ANGLE_STD, 3)
            r = self.rng.normal(0.0, GARBAGE_RATE_STD, 3)
            return roll + n[0], pitch + n[1], yaw + n[2], [float(x) for x in r]
        if kinds & {"stuck", "off"}:
            if self._stuck_att is None:
                self._stuck_att = (roll, pitch, yaw, list(rates))
            return self._stuck_att
        self._stuck_att = None
        return roll, pitch, yaw, rates

    def corrupt_imu(self, acc: list[float], gyro: list[float]) -> tuple[list[float], list[float]]:
        g, a = self.active.get("gyro"), self.active.get("accel")
        if self._stuck_imu is None:
            self._stuck_imu = (list(acc), list(gyro))
        if a == "garbage":
            acc = [float(x) for x in self.rng.normal(0.0, GARBAGE_ACC_STD, 3)]
        elif a in ("stuck", "off"):
            acc = self._stuck_imu[0] if a == "stuck" else [0.0, 0.0, 0.0]
        if g == "garbage":
            gyro = [float(x) for x in self.rng.normal(0.0, GARBAGE_RATE_STD, 3)]
        elif g in ("stuck", "off"):
            gyro = self._stuck_imu[1] if g == "stuck" else [0.0, 0.0, 0.0]
        if a is None and g is None:
            self._stuck_imu = (list(acc), list(gyro))  # keep the last good sample to freeze
        return acc, gyro


class FailureHost(Protocol):
    """What `inject` changes: the autopilot's failure state and the parts a failure reaches."""

    params: ParamTable
    failures: FailureState
    estimator: VisionEstimator
    vehicle: Vehicle
    events: list[tuple[float, str]]  # mode/arming/failsafe history for the harness

    def statustext(self, severity: int, text: str, now: float) -> None: ...


def inject(stub: FailureHost, unit_id: int, type_id: int, instance: int, now: float) -> int:
    """Apply one MAV_CMD_INJECT_FAILURE; returns the MAV_RESULT."""
    if int(stub.params["SYS_FAILURE_EN"]) != 1:
        stub.statustext(M.MAV_SEVERITY_WARNING, "Failure injection disabled (SYS_FAILURE_EN)", now)
        return M.MAV_RESULT_DENIED
    unit, kind = UNIT_NAMES.get(unit_id), TYPE_NAMES.get(type_id)
    if unit is None or kind is None or kind not in SUPPORTED[unit]:
        return M.MAV_RESULT_UNSUPPORTED
    f = stub.failures
    if kind == "ok":
        f.active.pop(unit, None)
    else:
        f.active[unit] = kind
    if unit == "vio":
        stub.estimator.set_failure(None if kind == "ok" else kind)
    elif unit == "motor":
        motors = stub.vehicle.motors_failed
        which = set(range(1, stub.vehicle.p.motors + 1)) if instance == 0 else {instance}
        if kind == "ok":
            motors -= which
        else:
            motors |= which
    stub.events.append((now, f"failure {unit} {kind} (instance {instance})"))
    stub.statustext(M.MAV_SEVERITY_WARNING, f"Failure injected: {unit} {kind}", now)
    return M.MAV_RESULT_ACCEPTED

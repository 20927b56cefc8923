"""Telemetry the stub streams, one builder per message id, and PX4's default rates per link.
A builder returns the message's type and fields (`framing.Fields`), which the stub frames at
once (`PixhawkStub.send_fields`).

Rates follow PX4's `onboard` profile on the companion link (attitude at 100 Hz, the navigator
levels its scans with it) and a lighter `normal` one on the ground-station link. Both are changed
per link by SET_MESSAGE_INTERVAL, and any builder answers REQUEST_MESSAGE.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from emulators import compiled
from emulators.pixhawk.context import Autopilot
from emulators.pixhawk.frames import euler_to_quat
from emulators.pixhawk.framing import Fields
from emulators.pixhawk.linkstate import LinkState
from emulators.pixhawk.vehicle import G

M = mavlink
COMPANION_RATES_HZ: dict[int, float] = {
    M.MAVLINK_MSG_ID_ATTITUDE: 100.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 100.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
    M.MAVLINK_MSG_ID_SYS_STATUS: 5.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0,
    M.MAVLINK_MSG_ID_HIGHRES_IMU: 50.0,
    M.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
}
GCS_RATES_HZ: dict[int, float] = {
    M.MAVLINK_MSG_ID_ATTITUDE: 20.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
    M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    M.MAVLINK_MSG_ID_HIGHRES_IMU: 10.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
}

# PX4 sensor bits of SYS_STATUS.
GYRO = M.MAV_SYS_STATUS_SENSOR_3D_GYRO
ACCEL = M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
MAG = M.MAV_SYS_STATUS_SENSOR_3D_MAG
BARO = M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
VISION = M.MAV_SYS_STATUS_SENSOR_VISION_POSITION
MOTORS = M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
AHRS = M.MAV_SYS_STATUS_AHRS
PREARM = M.MAV_SYS_STATUS_PREARM_CHECK
# The capability bits PX4's mavlink_main.cpp reports (docs/MAVLINK.md 4.1); 1024 is
# SET_ACTUATOR_TARGET, no longer named in pymavlink.
PX4_CAPABILITIES = 0xE4EF
PX4_VERSION = (1 << 24) | (14 << 16) | (0 << 8) | M.FIRMWARE_VERSION_TYPE_OFFICIAL

# HIGHRES_IMU fields_updated: every field, and the three gyro bits (x, y, z).
HIGHRES_ALL = 0x1FFF
HIGHRES_GYRO = 0x38

Builder = Callable[[Autopilot, LinkState, float], Fields | None]


def attitude(stub: Autopilot, lk: LinkState, now: float) -> Fields:
    roll, pitch, yaw, rates = stub.reported_attitude(now)
    return Fields(M.MAVLink_attitude_message, (stub.boot_ms(now), roll, pitch, yaw, *rates))


def attitude_quaternion(stub: Autopilot, lk: LinkState, now: float) -> Fields:
    roll, pitch, yaw, rates = stub.reported_attitude(now)
    return Fields(M.MAVLink_attitude_quaternion_message,
                  (stub.boot_ms(now), *euler_to_quat(roll, pitch, yaw), *rates, (0.0, 0.0, 0.0, 0.0)))


def local_position_ned(stub: Autopilot, lk: LinkState, now: float) -> Fields | None:
    if not stub.estimator.position_valid(now):
        return None  # EKF2 publishes no valid local position: PX4 stops the stream's content
    p, v = stub.estimated_state()  # estimated_position() on plain floats, bit for bit
    return Fields(M.MAVLink_local_position_ned_message, (stub.boot_ms(now), *p, *v))


def sys_status(stub: Autopilot, lk: LinkState, now: float) -> Fields:
    present = (GYRO if stub.has_gyro else 0) | ACCEL | MAG | BARO | MOTORS | AHRS | PREARM
    if stub.params["EKF2_EV_CTRL"] & 3:
        present |= VISION
    health = present
    for unit, bit in (("gyro", GYRO), ("accel", ACCEL), ("mag", MAG), ("baro", BARO)):
        if stub.failures.get(unit) is not None:
            health &= ~bit
    if not (stub.estimator.source == "truth" or stub.estimator.fresh(now)):
        health &= ~VISION
    if stub.arming_blocker(now) is not None:
        health &= ~PREARM
    if stub.failures.get("motor") is not None:
        health &= ~MOTORS
    return Fields(M.MAVLink_sys_status_message, (present, present, health, 250, 16200, -1, 87, 0,
                                                 stub.counters.bad_frames & 0xFFFF, 0, 0, 0, 0))


def extended_sys_state(stub: Autopilot, lk: LinkState, now: float) -> Fields:
    return Fields(M.MAVLink_extended_sys_state_message,
                  (M.MAV_VTOL_STATE_UNDEFINED, stub.landed_state()))


def highres_imu(stub: Autopilot, lk: LinkState, now: float) -> Fields:
    acc, gyro = stub.reported_imu(now)
    fields = HIGHRES_ALL if stub.has_gyro else HIGHRES_ALL & ~HIGHRES_GYRO
    return Fields(M.MAVLink_highres_imu_message, (int(now * 1e6), *acc, *gyro, 0.21, 0.0, 0.42,
                                                  1013.25, 0.0, 0.0, 25.0, fields))


def home_position(stub: Autopilot, lk: LinkState, now: float) -> Fields | None:
    if stub.home is None:
        return None
    x, y, z = stub.home[:3]
    return Fields(M.MAVLink_home_position_message,
                  (0, 0, 0, float(x), float(y), float(z),
                   tuple(euler_to_quat(0.0, 0.0, float(stub.home[3]))), 0.0, 0.0, 0.0, int(now * 1e6)))


def system_time(stub: Autopilot, lk: LinkState, now: float) -> Fields:
    return Fields(M.MAVLink_system_time_message, (0, stub.boot_ms(now)))  # no GPS: Unix time unknown


def autopilot_version(stub: Autopilot, lk: LinkState, now: float) -> Fields:
    return Fields(M.MAVLink_autopilot_version_message,
                  (PX4_CAPABILITIES, PX4_VERSION, 0, 0, 0, (0,) * 8, (0,) * 8, (0,) * 8, 0x26AC,
                   0x0032, 0x1234_5678_9ABC_0001, (0,) * 18))


def heartbeat(stub: Autopilot, lk: LinkState, now: float) -> Fields:
    return Fields.of(stub.heartbeat_message(lk))


BUILDERS: dict[int, Builder] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: heartbeat,
    M.MAVLINK_MSG_ID_ATTITUDE: attitude,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: attitude_quaternion,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: local_position_ned,
    M.MAVLINK_MSG_ID_SYS_STATUS: sys_status,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state,
    M.MAVLINK_MSG_ID_HIGHRES_IMU: highres_imu,
    M.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    M.MAVLINK_MSG_ID_SYSTEM_TIME: system_time,
    M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: autopilot_version,
}


def specific_force(acc_enu: np.ndarray, roll: float, pitch: float, yaw: float) -> list[float]:
    """`specific_force_frd` as plain floats, compiled when the kernels are built (the IMU
    stream's, 50 Hz: 2 us a call rather than numpy's 20)."""
    if compiled.available():
        return compiled.specific_force(np.asarray(acc_enu, float).tolist(), float(roll),
                                       float(pitch), float(yaw))
    return specific_force_frd(acc_enu, roll, pitch, yaw).tolist()


def specific_force_frd(acc_enu: np.ndarray, roll: float, pitch: float,
                       yaw: float) -> np.ndarray:
    """What an accelerometer on the body reads (FRD), from the world acceleration (ENU): the
    numpy path of `compiled.specific_force`."""
    f = np.asarray(acc_enu, float) + np.array([0.0, 0.0, G])
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    r = np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                  [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                  [-sp, cp * sr, cp * cr]])
    f_flu = r.T @ f
    # An accelerometer measures specific force; at rest FRD z reads -g.
    return np.array([f_flu[0], -f_flu[1], -f_flu[2]])

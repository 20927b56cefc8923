"""Handlers of the messages a client sends besides commands: setpoints, external vision,
parameters, TIMESYNC and PING. Each takes the stub, the link it came on, the message and the
simulated time of arrival."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from emulators.pixhawk.context import Autopilot
from emulators.pixhawk.control import Setpoint
from emulators.pixhawk.estimator import VisionSample
from emulators.pixhawk.frames import quat_to_yaw
from emulators.pixhawk.linkstate import LinkState
from emulators.pixhawk.params import decode_value

M = mavlink
Message = mavlink.MAVLink_message
# ODOMETRY pose frames EKF2 accepts as external vision: LOCAL_NED, MOCAP_NED (14), VISION_NED
# (16), ESTIM_NED (18), LOCAL_FRD. pymavlink 2.4.50 calls 14-18 RESERVED, so they are literals.
ODOMETRY_FRAMES = (M.MAV_FRAME_LOCAL_NED, 14, 16, 18, M.MAV_FRAME_LOCAL_FRD)


def on_setpoint(stub: Autopilot, lk: LinkState, m: Message, now: float) -> None:
    if not stub.targets_us(m) or m.coordinate_frame != M.MAV_FRAME_LOCAL_NED:
        return  # PX4 ignores the frames it does not support for offboard
    stub.setpoint = Setpoint.from_local_ned(m)
    stub.last_setpoint_t = now
    stub.counters.setpoints += 1


def on_vision(stub: Autopilot, lk: LinkState, m: Message, now: float) -> None:
    mtype = m.get_type()
    if mtype == "VISION_POSITION_ESTIMATE":
        pos, yaw, reset = np.array([m.x, m.y, m.z]), float(m.yaw), int(m.reset_counter)
    elif mtype == "ATT_POS_MOCAP":
        pos, yaw, reset = np.array([m.x, m.y, m.z]), quat_to_yaw(m.q), 0
    else:  # ODOMETRY: PX4 takes LOCAL_FRD / MOCAP_NED / VISION_NED / LOCAL_NED poses
        if m.frame_id not in ODOMETRY_FRAMES:
            return
        pos, yaw, reset = np.array([m.x, m.y, m.z]), quat_to_yaw(m.q), int(m.reset_counter)
    if not np.isfinite(pos).all() or not math.isfinite(yaw):
        return
    stub.counters.vision += 1
    p_true, yaw_true = stub.true_ned()
    stub.estimator.on_sample(VisionSample(now, pos, yaw, reset), p_true, yaw_true)
    if stub.home is None and stub.estimator.position_valid(now):
        stub.set_home()


def on_param(stub: Autopilot, lk: LinkState, m: Message, now: float) -> None:
    if not stub.targets_us(m):
        return
    mtype = m.get_type()
    if mtype == "PARAM_REQUEST_LIST":
        for i in range(len(stub.params)):
            stub.send_param(lk, i, now)
        return
    name = m.param_id if isinstance(m.param_id, str) else m.param_id.decode()
    name = name.rstrip("\x00")
    if mtype == "PARAM_REQUEST_READ":
        if m.param_index >= 0:
            stub.send_param(lk, m.param_index, now)
        elif stub.params.get(name) is not None:
            stub.send_param(lk, stub.params.index_of(name), now)
        return  # unknown names get no answer, as in PX4
    # PARAM_SET
    p = stub.params.get(name)
    if p is None:
        return
    stub.params.set(name, decode_value(m.param_value, m.param_type if m.param_type else p.type))
    stub.on_param_changed(name)
    index = stub.params.index_of(name)
    for other in stub.links:  # PX4 broadcasts the new value
        stub.send_param(other, index, now)


def on_timesync(stub: Autopilot, lk: LinkState, m: Message, now: float) -> None:
    if m.tc1 == 0:  # a request: answer with our clock, echo theirs
        stub.send(lk, lk.mav.timesync_encode(int((now - stub.t_boot) * 1e9), m.ts1), now)


def on_ping(stub: Autopilot, lk: LinkState, m: Message, now: float) -> None:
    if m.target_system == 0 and m.target_component == 0:  # a request, not a reply
        stub.send(lk, lk.mav.ping_encode(m.time_usec, m.seq, m.get_srcSystem(),
                                         m.get_srcComponent()), now)


HANDLERS: dict[str, Callable[[Autopilot, LinkState, Message, float], None]] = {
    "SET_POSITION_TARGET_LOCAL_NED": on_setpoint,
    "VISION_POSITION_ESTIMATE": on_vision,
    "ATT_POS_MOCAP": on_vision,
    "ODOMETRY": on_vision,
    "PARAM_REQUEST_LIST": on_param,
    "PARAM_REQUEST_READ": on_param,
    "PARAM_SET": on_param,
    "TIMESYNC": on_timesync,
    "PING": on_ping,
}

"""COMMAND_LONG / COMMAND_INT handling with PX4's results.

`handle` returns the MAV_RESULT for the COMMAND_ACK and, for requests, what to send after the ack
(PX4 acks a REQUEST_MESSAGE first and then sends the message). Unknown commands are UNSUPPORTED.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

from emulators.pixhawk import failures, modes, streams
from emulators.pixhawk.context import Autopilot
from emulators.pixhawk.linkstate import LinkState

M = mavlink
FORCE_MAGIC = 21196  # param2 of ARM_DISARM that skips the checks (PX4, MAVLink spec)
Result = tuple[int, Callable[[], None] | None]


def handle(stub: Autopilot, lk: LinkState, cmd: int, a: list[float], now: float) -> Result:
    fn = _COMMANDS.get(cmd)
    if fn is None:
        return M.MAV_RESULT_UNSUPPORTED, None
    try:
        return fn(stub, lk, a, now)
    except (ValueError, OverflowError):
        return M.MAV_RESULT_DENIED, None  # a NaN or infinite where a number is needed


def _arm_disarm(stub: Autopilot, lk: LinkState, a: list[float], now: float) -> Result:
    force = int(a[1]) == FORCE_MAGIC if math.isfinite(a[1]) else False
    if a[0] >= 0.5:
        blocker = stub.arming_blocker(now)
        if blocker is not None and not force:
            stub.statustext(M.MAV_SEVERITY_CRITICAL, f"Arming denied: {blocker}", now)
            return M.MAV_RESULT_TEMPORARILY_REJECTED, None
        stub.set_armed(True, now, "command")
        return M.MAV_RESULT_ACCEPTED, None
    if not stub.vehicle.state.landed and not force:
        stub.statustext(M.MAV_SEVERITY_CRITICAL, "Disarming denied: not landed", now)
        return M.MAV_RESULT_TEMPORARILY_REJECTED, None
    stub.set_armed(False, now, "forced" if force else "command")
    return M.MAV_RESULT_ACCEPTED, None


def _set_mode(stub: Autopilot, lk: LinkState, a: list[float], now: float) -> Result:
    base = int(a[0])
    if not base & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return M.MAV_RESULT_UNSUPPORTED, None
    main, sub = int(a[1]), int(a[2])
    if main == modes.OFFBOARD or main == modes.POSCTL:
        sub = 0
    if (main, sub) not in modes.SUPPORTED:
        return M.MAV_RESULT_UNSUPPORTED, None
    if main == modes.OFFBOARD and now < stub.reject_offboard_until:
        # A fault hook: an autopilot that will not go offboard (its own checks fail).
        stub.statustext(M.MAV_SEVERITY_CRITICAL, "Switching to Offboard is currently not "
                        "available", now)
        return M.MAV_RESULT_TEMPORARILY_REJECTED, None
    if main == modes.OFFBOARD and not stub.offboard_signal_fresh(now):
        stub.statustext(M.MAV_SEVERITY_CRITICAL, "Switching to Offboard is currently not "
                        "available", now)
        return M.MAV_RESULT_TEMPORARILY_REJECTED, None
    needs_position = (main, sub) != (modes.AUTO, modes.AUTO_LAND) and main != modes.OFFBOARD
    if needs_position and not stub.estimator.position_valid(now):
        stub.statustext(M.MAV_SEVERITY_CRITICAL, "Mode not available: no local position", now)
        return M.MAV_RESULT_TEMPORARILY_REJECTED, None
    stub.set_mode(main, sub, now, "command")
    return M.MAV_RESULT_ACCEPTED, None


def _takeoff(stub: Autopilot, lk: LinkState, a: list[float], now: float) -> Result:
    if not stub.estimator.position_valid(now):
        return M.MAV_RESULT_TEMPORARILY_REJECTED, None
    if not stub.armed:
        stub.set_home()  # PX4 takes home on arming; a takeoff before arming climbs from here
    stub.set_mode(modes.AUTO, modes.AUTO_TAKEOFF, now, "command")
    return M.MAV_RESULT_ACCEPTED, None


def _land(stub: Autopilot, lk: LinkState, a: list[float], now: float) -> Result:
    stub.set_mode(modes.AUTO, modes.AUTO_LAND, now, "command")
    return M.MAV_RESULT_ACCEPTED, None


def _set_message_interval(stub: Autopilot, lk: LinkState, a: list[float], now: float) -> Result:
    msg_id, us = int(a[0]), a[1]
    if msg_id not in streams.BUILDERS or msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        return M.MAV_RESULT_UNSUPPORTED, None
    if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
        return M.MAV_RESULT_DENIED, None  # PX4 keeps its heartbeat at 1 Hz
    if us < 0:
        lk.set_interval(msg_id, None, now)
    elif us == 0:
        defaults = streams.COMPANION_RATES_HZ if lk.kind == "companion" else streams.GCS_RATES_HZ
        rate = defaults.get(msg_id)
        lk.set_interval(msg_id, None if rate is None else 1.0 / rate, now)
    else:
        lk.set_interval(msg_id, max(us * 1e-6, 1e-3), now)  # PX4 caps streams near 1 kHz
    return M.MAV_RESULT_ACCEPTED, None


def _get_message_interval(stub: Autopilot, lk: LinkState, a: list[float], now: float) -> Result:
    msg_id = int(a[0])
    interval = lk.intervals.get(msg_id)
    us = -1 if interval is None else int(round(interval * 1e6))
    if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
        us = 1_000_000
    return M.MAV_RESULT_ACCEPTED, lambda: stub.send(
        lk, lk.mav.message_interval_encode(msg_id, us), now)


def _request_message(stub: Autopilot, lk: LinkState, a: list[float], now: float) -> Result:
    msg_id = int(a[0])
    if msg_id == M.MAVLINK_MSG_ID_PARAM_VALUE:
        index = int(a[1])
        if stub.params.at(index) is None:
            return M.MAV_RESULT_FAILED, None
        return M.MAV_RESULT_ACCEPTED, lambda: stub.send_param(lk, index, now)
    builder = streams.BUILDERS.get(msg_id)
    if builder is None:
        return M.MAV_RESULT_UNSUPPORTED, None
    built = builder(stub, lk, now)
    if built is None:
        return M.MAV_RESULT_FAILED, None  # e.g. HOME_POSITION before a home exists
    return M.MAV_RESULT_ACCEPTED, lambda: stub.send_fields(lk, built, now)  # after the ACK


def _request_capabilities(stub: Autopilot, lk: LinkState, a: list[float], now: float) -> Result:
    return M.MAV_RESULT_ACCEPTED, lambda: stub.send_message(
        lk, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, now)


def _inject_failure(stub: Autopilot, lk: LinkState, a: list[float], now: float) -> Result:
    return failures.inject(stub, int(a[0]), int(a[1]), int(a[2]), now), None


def _set_home(stub: Autopilot, lk: LinkState, a: list[float], now: float) -> Result:
    if a[0] >= 0.5 and stub.estimator.position_valid(now):
        stub.set_home()
        return M.MAV_RESULT_ACCEPTED, None
    return M.MAV_RESULT_UNSUPPORTED, None  # no global frame indoors


_COMMANDS: dict[int, Callable[[Autopilot, LinkState, list[float], float], Result]] = {
    M.MAV_CMD_COMPONENT_ARM_DISARM: _arm_disarm,
    M.MAV_CMD_DO_SET_MODE: _set_mode,
    M.MAV_CMD_NAV_TAKEOFF: _takeoff,
    M.MAV_CMD_NAV_LAND: _land,
    M.MAV_CMD_SET_MESSAGE_INTERVAL: _set_message_interval,
    M.MAV_CMD_GET_MESSAGE_INTERVAL: _get_message_interval,
    M.MAV_CMD_REQUEST_MESSAGE: _request_message,
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _request_capabilities,
    M.MAV_CMD_INJECT_FAILURE: _inject_failure,
    M.MAV_CMD_DO_SET_HOME: _set_home,
}

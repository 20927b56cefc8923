"""What the stub does with what arrives: bytes parsed per link (a bad frame is counted and the
parser resynchronised, never a crash), each valid message routed to its handler or to the
command table, a COMMAND_ACK for every command, and the companion hook called after handling."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from emulators.pixhawk import commands, handlers
from emulators.pixhawk.context import Autopilot
from emulators.pixhawk.linkstate import COMPID, SYSID, LinkState

M = mavlink


def on_bytes(stub: Autopilot, lk: LinkState, data: bytes, now: float) -> None:
    try:
        msgs = lk.parser.parse_buffer(data) or []
    except Exception:  # noqa: BLE001 - never crash on bytes; resynchronise
        stub.counters.bad_frames += 1
        lk.parser = M.MAVLink(None, srcSystem=SYSID, srcComponent=COMPID)
        lk.parser.robust_parsing = True
        return
    for m in msgs:
        if isinstance(m, (M.MAVLink_bad_data, M.MAVLink_unknown)):
            stub.counters.bad_frames += 1
            stub.counters.bad_bytes += len(m.data)
            continue
        try:
            stub.handle(lk, m, now)
        except Exception as e:  # noqa: BLE001 - a message that breaks a handler is bad input
            stub.counters.handler_errors += 1
            stub.last_handler_error = f"{m.get_type()}: {e!r}"


def handle(stub: Autopilot, lk: LinkState, m: mavlink.MAVLink_message, now: float) -> None:
    src = (m.get_srcSystem(), m.get_srcComponent())
    if src == (SYSID, COMPID):
        return  # our own echo
    stub.counters.messages += 1
    mtype = m.get_type()
    stub.counters.rx[mtype] += 1
    if stub.failures.mavlink_off and mtype != "COMMAND_LONG":
        return  # the link is "dead"; only the command that can revive it gets through
    if src not in lk.peers:
        lk.peers.add(src)
        stub.send_heartbeat(now, only=lk)  # fast discovery (docs/MAVLINK.md 6)
    try:
        if mtype in ("COMMAND_LONG", "COMMAND_INT"):
            _on_command(stub, lk, m, now)
        elif (handler := handlers.HANDLERS.get(mtype)) is not None:
            handler(stub, lk, m, now)
    finally:
        # After handling, so the hook sees the counters and state this message changed.
        if lk.kind == "companion" and stub.on_companion_message is not None:
            stub.on_companion_message(m, now)


def _on_command(stub: Autopilot, lk: LinkState, m: mavlink.MAVLink_message, now: float) -> None:
    if not stub.targets_us(m):
        return
    if stub.failures.mavlink_off and m.command != M.MAV_CMD_INJECT_FAILURE:
        return
    stub.counters.commands += 1
    if m.get_type() == "COMMAND_INT":
        args = [m.param1, m.param2, m.param3, m.param4, float(m.x), float(m.y), m.z]
    else:
        args = [m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7]
    result, after = commands.handle(stub, lk, m.command, args, now)
    stub.send(lk, lk.mav.command_ack_encode(m.command, result, 0, 0, m.get_srcSystem(),
                                            m.get_srcComponent()), now)
    if after is not None:
        after()

"""The streams refill one message object per link and message type (`LinkState.refill`): what
goes on the wire must be the bytes a new message of the same fields packs to, tick after tick,
and a message requested with REQUEST_MESSAGE, sent after its ACK, keeps the fields it was built
with whatever the streams send in between."""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from emulators.loop import LoopDevice  # noqa: E402
from emulators.pixhawk import PixhawkStub, commands  # noqa: E402
from emulators.pixhawk.linkstate import LinkState  # noqa: E402
from emulators.pixhawk.streams import COMPANION_RATES_HZ  # noqa: E402


class _Wire(LoopDevice):
    """A link that keeps what the stub sends."""

    url = "test:"

    def __init__(self) -> None:
        self.sent: list[bytes] = []
        self.on_bytes = None
        self.tap = None

    def send(self, data: bytes, now: float) -> None:
        self.sent.append(data)

    def close(self) -> None:
        pass

    def describe(self) -> dict:
        return {"url": self.url}


def _state() -> LinkState:
    return LinkState(_Wire(), "companion", COMPANION_RATES_HZ, 0.0)  # type: ignore[arg-type]


def test_refilled_messages_pack_to_the_bytes_of_new_ones() -> None:
    reused, fresh = _state(), _state()
    for k in range(5):
        fields = (10 * k, 0.1 * k, -0.2, 0.3 + k, 0.01, -0.02 * k, 0.03)
        a = reused.refill(reused.mav.attitude_encode, *fields).pack(reused.mav)
        assert a == fresh.mav.attitude_encode(*fields).pack(fresh.mav)
        imu = (k, 0.1, 0.2, -9.8, 0.0, k * 1e-3, 0.0, 0.21, 0.0, 0.42, 1013.25, 0.0, 0.0, 25.0,
               0x1FFF)
        assert (reused.refill(reused.mav.highres_imu_encode, *imu).pack(reused.mav)
                == fresh.mav.highres_imu_encode(*imu).pack(fresh.mav))
        for lk in (reused, fresh):
            lk.mav.seq = (lk.mav.seq + 1) % 256


def test_one_object_per_message_type_and_link() -> None:
    lk = _state()
    first = lk.refill(lk.mav.attitude_encode, 1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    again = lk.refill(lk.mav.attitude_encode, 2, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert first is again and (again.time_boot_ms, again.roll) == (2, 0.5)
    other = lk.refill(lk.mav.local_position_ned_encode, 2, 1.0, 2.0, 3.0, 0.0, 0.0, 0.0)
    assert other is not first and isinstance(other, mavlink.MAVLink_local_position_ned_message)
    assert _state().refill(_state().mav.attitude_encode, 1, 0, 0, 0, 0, 0, 0) is not first


def test_a_requested_message_keeps_its_fields_past_the_next_tick() -> None:
    wire = _Wire()
    stub = PixhawkStub(companion=wire)
    lk = stub.links[0]
    result, send_later = commands.handle(stub, lk, mavlink.MAV_CMD_REQUEST_MESSAGE,
                                         [mavlink.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0], 0.5)
    assert result == mavlink.MAV_RESULT_ACCEPTED and send_later is not None
    stub.advance(0.75)  # the streams' ticks refill the link's ATTITUDE
    send_later()
    parser = mavlink.MAVLink(None)
    boot_ms = [m.time_boot_ms for m in parser.parse_buffer(b"".join(wire.sent)) or []
               if m.get_type() == "ATTITUDE"]
    assert boot_ms[-2:] == [750, 500]  # the tick's, then the request's as it was built

"""The stub's messages framed from their fields (emulators/pixhawk/framing.py) are the bytes
pymavlink packs: for every message type the stub streams or answers with, any field values and
any sequence number, defaults left out as the encoders allow; and a flying stub's whole output
is the same as when pymavlink packs each message, sequence numbers and counters included."""

from __future__ import annotations

import os
import struct

os.environ.setdefault("MAVLINK20", "1")

import pytest  # noqa: E402
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from emulators.loop import LoopDevice  # noqa: E402
from emulators.pixhawk import PixhawkStub, commands, streams  # noqa: E402
from emulators.pixhawk.framing import Fields, framer  # noqa: E402

# Every type a builder makes (streams.BUILDERS), by its class.
STREAMED = [mavlink.mavlink_map[msg_id] for msg_id in streams.BUILDERS]

_INTS = {"int8_t": (-128, 127), "uint8_t": (0, 255), "int16_t": (-2**15, 2**15 - 1),
         "uint16_t": (0, 2**16 - 1), "int32_t": (-2**31, 2**31 - 1), "uint32_t": (0, 2**32 - 1),
         "int64_t": (-2**63, 2**63 - 1), "uint64_t": (0, 2**64 - 1)}


def _scalar(fieldtype: str) -> st.SearchStrategy:
    if fieldtype == "float":  # what a float32 holds, zeros of both signs and NaN included
        return st.one_of(st.floats(width=32), st.sampled_from([0.0, -0.0]))
    if fieldtype == "double":
        return st.floats()
    lo, hi = _INTS[fieldtype]
    return st.one_of(st.just(0), st.integers(lo, hi))


def _values(cls: type[mavlink.MAVLink_message]) -> st.SearchStrategy:
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    fields = []
    for name, fieldtype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        n = lengths[name]
        one = _scalar(fieldtype)
        fields.append(st.lists(one, min_size=n, max_size=n).map(tuple) if n else one)
    return st.tuples(*fields)


def _packed(cls: type[mavlink.MAVLink_message], values: tuple, seq: int) -> bytes:
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    mav.seq = seq
    return cls(*values).pack(mav)


@pytest.mark.parametrize("cls", STREAMED, ids=lambda c: c.msgname)
@settings(max_examples=150, deadline=None)
@given(data=st.data(), seq=st.integers(0, 255))
def test_a_framed_message_is_what_pymavlink_packs(cls: type[mavlink.MAVLink_message],
                                                  data: st.DataObject, seq: int) -> None:
    values = data.draw(_values(cls))
    assert framer(cls).frame(seq, 1, 1, values) == _packed(cls, values, seq)


@pytest.mark.parametrize("cls", STREAMED, ids=lambda c: c.msgname)
def test_all_zero_fields_keep_one_payload_byte(cls: type[mavlink.MAVLink_message]) -> None:
    zeros = _zero_values(cls)
    frame = framer(cls).frame(0, 1, 1, zeros)
    assert frame == _packed(cls, zeros, 0) and frame[1] == 1  # the length byte


def _zero_values(cls: type[mavlink.MAVLink_message]) -> tuple:
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    return tuple((0,) * lengths[n] if lengths[n] else 0 for n in cls.fieldnames)


def test_fields_left_out_take_the_encoders_defaults() -> None:
    # SYS_STATUS's extended sensor bits and HIGHRES_IMU's id are extensions the builders omit.
    status = (1, 2, 3, 250, 16200, -1, 87, 0, 5, 0, 0, 0, 0)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    assert (framer(mavlink.MAVLink_sys_status_message).frame(9, 1, 1, status)
            == _with_seq(mav, 9).sys_status_encode(*status).pack(mav))
    imu = (7, 0.1, 0.2, -9.8, 0.0, 1e-3, 0.0, 0.21, 0.0, 0.42, 1013.25, 0.0, 0.0, 25.0, 0x1FFF)
    assert (framer(mavlink.MAVLink_highres_imu_message).frame(255, 1, 1, imu)
            == _with_seq(mav, 255).highres_imu_encode(*imu).pack(mav))


def _with_seq(mav: mavlink.MAVLink, seq: int) -> mavlink.MAVLink:
    mav.seq = seq
    return mav


def test_a_field_out_of_range_fails_as_in_pymavlink() -> None:
    values = (1, 2, 3, 250, 16200, -1, 300, 0, 0, 0, 0, 0, 0)  # battery_remaining is an int8
    with pytest.raises(struct.error):
        _packed(mavlink.MAVLink_sys_status_message, values, 0)
    with pytest.raises(struct.error):
        framer(mavlink.MAVLink_sys_status_message).frame(0, 1, 1, values)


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


def _stream(through_pymavlink: bool) -> tuple[list[bytes], dict]:
    wire = _Wire()
    stub = PixhawkStub(companion=wire, position_source="truth")  # a valid local position
    if through_pymavlink:
        stub.send_fields = lambda lk, f, now: stub.send(lk, f.message(), now)  # type: ignore[method-assign]
    lk = stub.links[0]
    lk.set_interval(mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0.5, 0.0)
    lk.set_interval(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0.7, 0.0)
    stub.home = (1.0, -2.0, 0.5, 0.3)
    for k in range(1, 400):  # 4 s of the streams: every sequence number, wrapping past 255
        stub.advance(k * 0.01)
    return wire.sent, dict(lk.tx_counts)


def test_a_stubs_streams_are_the_bytes_pymavlink_packs() -> None:
    framed, counts = _stream(through_pymavlink=False)
    packed, packed_counts = _stream(through_pymavlink=True)
    assert len(framed) > 256 and framed == packed and counts == packed_counts
    seen = {m.get_msgId() for m in mavlink.MAVLink(None).parse_buffer(b"".join(framed)) or []}
    assert {cls.id for cls in STREAMED} <= seen


def test_a_requested_message_keeps_its_fields_past_the_next_tick() -> None:
    wire = _Wire()
    stub = PixhawkStub(companion=wire)
    lk = stub.links[0]
    result, send_later = commands.handle(stub, lk, mavlink.MAV_CMD_REQUEST_MESSAGE,
                                         [mavlink.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0], 0.5)
    assert result == mavlink.MAV_RESULT_ACCEPTED and send_later is not None
    stub.advance(0.75)  # the streams' ticks send newer ATTITUDEs in between
    send_later()
    parser = mavlink.MAVLink(None)
    boot_ms = [m.time_boot_ms for m in parser.parse_buffer(b"".join(wire.sent)) or []
               if m.get_type() == "ATTITUDE"]
    assert boot_ms[-2:] == [750, 500]  # the tick's, then the request's as it was built


def test_fields_of_a_message_frame_to_its_bytes() -> None:
    msg = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    fields = Fields.of(msg)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    assert fields.msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT
    assert framer(fields.cls).frame(0, 1, 1, fields.values) == msg.pack(mav)


def test_frames_are_checked_by_the_compiled_crc() -> None:
    # pymavlink falls back to a pure-Python CRC without fastcrc, at 4 us a frame: a lockstep
    # flight frames some 30 000 of them (docs/BENCHMARKS.md, lockstep).
    assert mavlink.mcrf4xx is not None, "fastcrc is not installed (pyproject.toml)"


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300), st.integers(0, 0xFFFF))
def test_the_compiled_crc_is_the_pure_python_one(data: bytes, start: int) -> None:
    slow, fast = mavlink._x25crc_slow(), mavlink._x25crc_fast()
    slow.crc = fast.crc = start
    slow.accumulate(data)
    fast.accumulate(data)
    assert fast.crc == slow.crc

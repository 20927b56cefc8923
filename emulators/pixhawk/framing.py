"""MAVLink 2 frames of one message type straight from its field values, by pymavlink's own
definitions of the type (its payload `Struct`, wire order of fields, CRC extra and defaults) and
its CRC function: the bytes `cls(*values).pack(mav)` gives, without building the message object,
its header object and their buffers. A stream's message is framed as soon as it
is built and never kept, so the object is all cost: 7.8 -> 1.1 us an ATTITUDE.

Unsigned frames only; a link that signs packs through pymavlink (`Fields.message`).
tests/pixhawk/test_framing.py checks every message type the stub streams against pymavlink's
`pack`, sequence numbers and defaults included.
"""

from __future__ import annotations

import inspect
import struct
from functools import cache
from typing import NamedTuple

from pymavlink.dialects.v20 import common as mavlink

_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_STX = 253  # MAVLink 2's start byte


def _x25(data: bytes) -> int:
    return mavlink.x25crc(data).crc


# pymavlink's own CRC function, called without its accumulator object where fastcrc gives it one.
_crc = mavlink.mcrf4xx or _x25


class Framer:
    """One message type's frames: `frame(seq, src_system, src_component, values)` with the
    values in the order of the type's `fieldnames` (the `*_encode` arguments), trailing ones
    with defaults left out as the encoder allows."""

    def __init__(self, cls: type[mavlink.MAVLink_message]) -> None:
        self.cls = cls
        names = list(cls.fieldnames)
        params = inspect.signature(cls.__init__).parameters
        self.defaults = tuple(params[n].default for n in names)
        # Where each wire field's value sits among the values, and how many elements it packs
        # (pymavlink packs an array but a char array element by element).
        self.wire = [(names.index(n), length)
                     for n, length in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True)]
        self.in_order = all(i == k and length == 0 for k, (i, length) in enumerate(self.wire))
        self.payload = cls.unpacker
        self.msg_id = cls.id
        self.crc_extra = bytes([cls.crc_extra])

    def values(self, given: tuple) -> tuple:
        """The given values with the defaults of those left out."""
        return given + self.defaults[len(given):] if len(given) < len(self.defaults) else given

    def frame(self, seq: int, src_system: int, src_component: int, given: tuple) -> bytes:
        values = given if len(given) == len(self.defaults) else self.values(given)
        if self.in_order:
            payload = self.payload.pack(*values)
        else:
            flat: list = []
            for i, length in self.wire:
                if length:
                    flat.extend(values[i][:length])
                else:
                    flat.append(values[i])
            payload = self.payload.pack(*flat)
        # MAVLink 2 drops a payload's trailing zeros, keeping at least one byte.
        payload = payload.rstrip(b"\0") or b"\0"
        head = _HEADER.pack(_STX, len(payload), 0, 0, seq, src_system, src_component,
                            self.msg_id & 0xFFFF, self.msg_id >> 16)
        body = head + payload
        # The CRC runs over the frame after its start byte, then the type's CRC extra.
        return body + _CRC.pack(_crc(body[1:] + self.crc_extra))


@cache
def framer(cls: type[mavlink.MAVLink_message]) -> Framer:
    """The one `Framer` of a message type."""
    return Framer(cls)


class Fields(NamedTuple):
    """One message as its type and field values (the `*_encode` arguments, in order): what the
    stream builders return. A tuple, so a REQUEST_MESSAGE reply sent later keeps its values."""

    cls: type[mavlink.MAVLink_message]
    values: tuple

    @property
    def msg_id(self) -> int:
        return self.cls.id

    @classmethod
    def of(cls, msg: mavlink.MAVLink_message) -> Fields:
        """The fields of a pymavlink message."""
        return cls(type(msg), tuple(getattr(msg, n) for n in msg.fieldnames))

    def message(self) -> mavlink.MAVLink_message:
        """The pymavlink message of these values (for what frames through pymavlink)."""
        return self.cls(*self.values)

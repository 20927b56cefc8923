"""SCIP 2.0 wire format: checksums, character encodings, data blocks and reply framing.

Everything here is pure bytes in, bytes out (no device state, no clock), so each piece is checked
against the worked examples and real captures in docs/SCIP.md sections 1 and 3. `parse_reply` is the
decoding side, used by the tests and usable by any Python client.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

LF = b"\n"
BLOCK = 64  # characters of data per line before its sum (docs/SCIP.md 2.12, "Data blocks")
TIMER_MODULO = 1 << 24  # the 24-bit millisecond timer (docs/SCIP.md 5)
# Tag ("string characters") alphabet and length (docs/SCIP.md 1.1).
TAG_MAX = 16
TAG_CHARS = frozenset(b"abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789 ._+@")


def checksum(data: bytes) -> bytes:
    """The one-character SCIP sum: (sum of bytes) & 0x3F, plus 0x30 (docs/SCIP.md 1.2)."""
    return bytes(((sum(data) & 0x3F) + 0x30,))


def encode(value: int, chars: int) -> bytes:
    """Big-endian 6-bit encoding in `chars` characters (2, 3 or 4; docs/SCIP.md 1.3)."""
    if not 0 <= value < 1 << (6 * chars):
        raise ValueError(f"{value} does not fit in {chars} SCIP characters")
    return bytes(((value >> (6 * (chars - 1 - i))) & 0x3F) + 0x30 for i in range(chars))


def decode(data: bytes) -> int:
    """Inverse of `encode` for any length."""
    v = 0
    for c in data:
        v = (v << 6) | ((c - 0x30) & 0x3F)
    return v


def encode_array(values: np.ndarray, chars: int) -> bytes:
    """Vectorized `encode` of many values, concatenated (one scan is 1081 values at 40 Hz)."""
    v = np.asarray(values, dtype=np.int64)
    shifts = 6 * np.arange(chars - 1, -1, -1, dtype=np.int64)
    digits = ((v[:, None] >> shifts[None, :]) & 0x3F) + 0x30
    return digits.astype(np.uint8).tobytes()


def decode_array(data: bytes, chars: int) -> np.ndarray:
    """Inverse of `encode_array`."""
    a = (np.frombuffer(data, dtype=np.uint8).astype(np.int64) - 0x30).reshape(-1, chars)
    shifts = 6 * np.arange(chars - 1, -1, -1, dtype=np.int64)
    return (a << shifts[None, :]).sum(axis=1)


def data_lines(payload: bytes) -> list[bytes]:
    """Cut encoded data into 64-character lines, each followed by its sum. Values straddle lines,
    and a payload that is a multiple of 64 gets no extra empty line (docs/SCIP.md 2.12)."""
    n = len(payload)
    lines = -(-n // BLOCK)
    # Every line's `checksum` at once (zeros pad the last line and add nothing to its sum).
    padded = np.zeros(lines * BLOCK, dtype=np.uint8)
    padded[:n] = np.frombuffer(payload, dtype=np.uint8)
    sums = ((padded.reshape(lines, BLOCK).sum(axis=1, dtype=np.int64) & 0x3F) + 0x30)
    sums_b = sums.astype(np.uint8).tobytes()
    return [payload[i * BLOCK : (i + 1) * BLOCK] + sums_b[i : i + 1] for i in range(lines)]


def data_block(payload: bytes) -> bytes:
    """`data_lines(payload)`, each followed by LF, as one bytes object built in one pass (a
    scan's 52 lines at 40 Hz on each scanner): the same bytes as joining them."""
    n = len(payload)
    if n == 0:
        return b""
    lines = -(-n // BLOCK)
    data = np.zeros(lines * BLOCK, dtype=np.uint8)
    data[:n] = np.frombuffer(payload, dtype=np.uint8)
    data = data.reshape(lines, BLOCK)  # zeros pad the last line and add nothing to its sum
    rows = np.empty((lines, BLOCK + 2), dtype=np.uint8)
    rows[:, :BLOCK] = data
    rows[:, BLOCK] = (data.sum(axis=1, dtype=np.int64) & 0x3F) + 0x30
    rows[:, BLOCK + 1] = LF[0]
    flat = rows.reshape(-1)
    short = lines * BLOCK - n  # the zeros padding the last line, between its data and its sum
    if short:
        return flat[: len(flat) - 2 - short].tobytes() + flat[-2:].tobytes()
    return flat.tobytes()


def status_line(status: bytes) -> bytes:
    """Two status characters and their sum, e.g. b"00P" (docs/SCIP.md 1.2)."""
    return status + checksum(status)


def info_line(key: str, value: str) -> bytes:
    """A VV/PP/II line `KEY:value;s`; the sum covers the text before the `;` (docs/SCIP.md 1.2)."""
    text = f"{key}:{value}".encode("latin-1")
    return text + b";" + checksum(text)


def timestamp_line(ms: int) -> bytes:
    """The 4-character timer value and its sum (docs/SCIP.md 2.6, 2.12)."""
    t = encode(ms % TIMER_MODULO, 4)
    return t + checksum(t)


def frame(echo: bytes, status: bytes, lines: Sequence[bytes] = ()) -> bytes:
    """One SCIP 2.0 reply: echo, status + sum, payload lines, and the closing empty line."""
    return frame_block(echo, status, b"".join(line + LF for line in lines))


def frame_block(echo: bytes, status: bytes, block: bytes) -> bytes:
    """`frame` of payload lines already joined, each followed by LF (`block`)."""
    return echo + LF + status_line(status) + LF + block + LF


def frame_scip11(echo: bytes, status: bytes, lines: Sequence[bytes] = ()) -> bytes:
    """A SCIP 1.1 reply: a one-character status and no sums anywhere (docs/SCIP.md 4)."""
    return echo + LF + status + LF + b"".join(line + LF for line in lines) + LF


def tag_error(tag: bytes) -> bytes | None:
    """The status for a bad `;` string: 0G too long, 0H bad characters (docs/SCIP.md 1.1)."""
    if len(tag) > TAG_MAX:
        return b"0G"
    if any(c not in TAG_CHARS for c in tag):
        return b"0H"
    return None


# --- decoding side ---------------------------------------------------------------------------


class ReplyError(ValueError):
    """A reply that is not well-formed SCIP 2.0."""


@dataclass
class Reply:
    """One decoded reply. `lines` are the payload lines with their sums removed."""

    echo: bytes
    status: bytes
    lines: list[bytes] = field(default_factory=list)

    @property
    def timestamp(self) -> int:
        return decode(self.lines[0])

    def data(self, chars: int) -> np.ndarray:
        """The values of a scan reply (after the timestamp line)."""
        return decode_array(b"".join(self.lines[1:]), chars)

    def info(self) -> dict[str, str]:
        """The key:value fields of VV/PP/II."""
        out: dict[str, str] = {}
        for line in self.lines:
            key, _, value = line.decode("latin-1").partition(":")
            out[key] = value
        return out


def parse_reply(raw: bytes, *, info: bool | None = None) -> Reply:
    """Decode one reply (echo through the empty line, LFs included) and verify every sum.

    Info lines (`KEY:value;s`, sum before the `;`) are the payload of VV, PP and II; `info`
    overrides that (`;` and `:` are also data characters, so the bytes alone cannot tell).
    """
    if not raw.endswith(b"\n\n"):
        raise ReplyError(f"reply does not end with an empty line: {raw[-8:]!r}")
    parts = raw[:-2].split(b"\n")
    if len(parts) < 2:
        raise ReplyError(f"reply has no status line: {raw!r}")
    echo, status = parts[0], parts[1]
    if len(status) != 3 or checksum(status[:2]) != status[2:]:
        raise ReplyError(f"bad status line {status!r}")
    lines = []
    for line in parts[2:]:
        if not line:
            raise ReplyError(f"empty line inside a reply: {raw!r}")
        is_info = info if info is not None else echo[:2] in (b"VV", b"PP", b"II")
        if is_info and line[-2:-1] != b";":
            raise ReplyError(f"info line without ';' before its sum: {line!r}")
        body = line[:-2] if is_info else line[:-1]
        if checksum(body) != line[-1:]:
            raise ReplyError(f"bad sum on line {line!r}")
        lines.append(body)
    return Reply(echo, status[:2], lines)

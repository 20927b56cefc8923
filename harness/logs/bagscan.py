"""A ROS 1 bag (format 2.0) read front to back, record by record, without its index: what is
left of a bag whose index is damaged or missing (a recorder killed before it closed the file),
and old bags whose connection records rosbags' indexed reader refuses (2010-era definitions
with `roslib/Header`). Format: http://wiki.ros.org/Bags/Format/2.0 (op codes below)."""

from __future__ import annotations

import bz2
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from harness.logs.model import LogError

OP_MSG_DATA, OP_BAG_HEADER, OP_CHUNK, OP_CONNECTION = 0x02, 0x03, 0x05, 0x07
MAGIC = b"#ROSBAG V2.0\n"


@dataclass
class Connection:
    topic: str
    msgtype: str  # as the bag spells it: sensor_msgs/LaserScan
    msgdef: str


@dataclass
class Scanned:
    """Connections by id, messages in file order (connection id, log time ns, raw bytes), and
    why the scan stopped early, if it did."""

    connections: dict[int, Connection] = field(default_factory=dict)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)
    stopped: str = ""


def _fields(header: bytes) -> dict[str, bytes]:
    out, i = {}, 0
    while i + 4 <= len(header):
        (n,) = struct.unpack_from("<I", header, i)
        name, _, value = header[i + 4:i + 4 + n].partition(b"=")
        out[name.decode(errors="replace")] = value
        i += 4 + n
    return out


def _records(buf: bytes, start: int = 0) -> Iterator[tuple[int, dict[str, bytes], bytes]]:
    """(offset, header fields, data) of each record; raises ValueError at a torn one."""
    i = start
    while i < len(buf):
        if i + 4 > len(buf):
            raise ValueError(f"record header length cut at byte {i}")
        (hlen,) = struct.unpack_from("<I", buf, i)
        if i + 8 + hlen > len(buf):
            raise ValueError(f"record at byte {i} cut in its header")
        header = _fields(buf[i + 4:i + 4 + hlen])
        (dlen,) = struct.unpack_from("<I", buf, i + 4 + hlen)
        d0 = i + 8 + hlen
        if d0 + dlen > len(buf):
            raise ValueError(f"record at byte {i} cut in its data")
        yield i, header, buf[d0:d0 + dlen]
        i = d0 + dlen


def _op(header: dict[str, bytes]) -> int:
    op = header.get("op", b"")
    return op[0] if len(op) == 1 else -1


def _take(rec: Scanned, header: dict[str, bytes], data: bytes) -> None:
    op = _op(header)
    if op == OP_CONNECTION:
        (conn,) = struct.unpack("<I", header["conn"])
        c = _fields(data)
        rec.connections.setdefault(conn, Connection(
            header["topic"].decode(errors="replace"), c.get("type", b"").decode(errors="replace"),
            c.get("message_definition", b"").decode(errors="replace")))
    elif op == OP_MSG_DATA:
        (conn,) = struct.unpack("<I", header["conn"])
        sec, nsec = struct.unpack("<II", header["time"])
        rec.messages.append((conn, sec * 1_000_000_000 + nsec, data))


def _chunk(header: dict[str, bytes], data: bytes) -> bytes:
    kind = header.get("compression", b"none").decode(errors="replace")
    if kind == "none":
        return data
    if kind == "bz2":
        return bz2.decompress(data)
    if kind == "lz4":
        try:
            import lz4.frame  # type: ignore[import-not-found]
        except ImportError:
            raise ValueError("an lz4-compressed chunk needs the lz4 package") from None
        return lz4.frame.decompress(data)
    raise ValueError(f"chunk compression {kind!r} is unknown")


def scan_bag(path: Path) -> Scanned:
    """Every connection and message found in the chunks, in file order, up to the first torn
    record (where a killed recorder stopped writing)."""
    try:
        buf = path.read_bytes()
    except OSError as e:
        raise LogError(f"{path}: cannot read: {e.strerror or e}") from None
    if not buf.startswith(MAGIC):
        raise LogError(f"{path}: not a ROS bag 2.0 file")
    rec = Scanned()
    try:
        for off, header, data in _records(buf, len(MAGIC)):
            op = _op(header)
            if op == OP_CHUNK:
                try:
                    for _, h, d in _records(_chunk(header, data)):
                        _take(rec, h, d)
                except (ValueError, OSError, KeyError, struct.error) as e:
                    rec.stopped = f"chunk at byte {off}: {e}"
                    break
            else:
                _take(rec, header, data)  # connection records of the index section
    except (ValueError, KeyError, struct.error) as e:
        rec.stopped = str(e)
    return rec

"""The estimate-only MAVLink 2 side of a peer: HEARTBEAT and VISION_POSITION_ESTIMATE.

CONTRACT.md: heartbeat at 1 Hz as an onboard computer, one VISION_POSITION_ESTIMATE per processed
scan in the map frame sent NED-style (x, -y, -z, -yaw), `usec` from the scan timestamp, and each
scan's answer in one write. Time here is always the scan time passed in, never the wall clock.
Incoming bytes are drained and ignored (an estimate-only peer needs nothing from the autopilot).
"""

from __future__ import annotations

import math
import os

os.environ.setdefault("MAVLINK20", "1")

import serial  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

SYSID = 1  # the vehicle's system, as a companion computer on it
COMPID = mavlink.MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY
HEARTBEAT_PERIOD_MS = 1000


class LinkError(ValueError):
    """A --mavlink string this peer cannot open."""


def serial_path(url: str) -> tuple[str, int]:
    """`serial:PATH[:BAUD]`, `serial://PATH:BAUD` or a bare device path -> (path, baud)."""
    rest = url
    for prefix in ("serial://", "serial:"):
        if url.startswith(prefix):
            rest = url[len(prefix):]
            break
    else:
        if ":" in url and not url.startswith("/"):
            raise LinkError(f"--mavlink {url!r}: expected serial:PATH:BAUD or a device path")
    path, _, baud = rest.rpartition(":")
    if not path or not baud.isdigit():
        path, baud = rest, "921600"
    if not path:
        raise LinkError(f"--mavlink {url!r}: no device path")
    return path, int(baud)


class MavlinkOut:
    """The autopilot link: drains input, writes one packed answer per scan."""

    def __init__(self, url: str) -> None:
        path, baud = serial_path(url)
        self.port = serial.Serial(path, baudrate=baud, timeout=0)
        self.mav = mavlink.MAVLink(None, srcSystem=SYSID, srcComponent=COMPID)
        self._next_heartbeat_ms: int | None = None
        self.sent = 0

    def drain(self) -> int:
        """Read and discard everything readable now; returns the byte count."""
        total = 0
        while True:
            n = self.port.in_waiting
            if not n:
                return total
            total += len(self.port.read(n))

    def answer(self, stamp_ms: int, x: float, y: float, z: float, yaw: float) -> bytes:
        """One scan's answer (map frame, ENU-style in; NED-style out), written in one piece."""
        buf = bytearray()
        if self._next_heartbeat_ms is None or stamp_ms >= self._next_heartbeat_ms:
            buf += self.mav.heartbeat_encode(mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                                             mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                             mavlink.MAV_STATE_ACTIVE).pack(self.mav)
            self.mav.seq = (self.mav.seq + 1) % 256
            nxt = (self._next_heartbeat_ms or stamp_ms) + HEARTBEAT_PERIOD_MS
            self._next_heartbeat_ms = nxt if nxt > stamp_ms else stamp_ms + HEARTBEAT_PERIOD_MS
        yaw_ned = -math.atan2(math.sin(yaw), math.cos(yaw))
        buf += self.mav.vision_position_estimate_encode(
            stamp_ms * 1000, x, -y, -z, 0.0, 0.0, yaw_ned).pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.port.write(bytes(buf))
        self.sent += 1
        return bytes(buf)

    def close(self) -> None:
        try:
            self.port.close()
        except (OSError, serial.SerialException):
            pass

"""A small SCIP 2.0 client of our own for the horizontal UTM-30LX (no code from the emulators),
on a serial device or, for the Ethernet models, `tcp:HOST:PORT`.

Setup (docs/SCIP.md 2.2-2.4, 6.1): an empty line, `QT`, `PP` for the geometry, then `MD` over the
full range, cluster 1, count 0 (unlimited), skip 0 (40 Hz) unless a lower rate is asked for. Scans are parsed line by line with a small
state machine (docs/SCIP.md 1.1, 1.2, 2.12): echo, status `99b`, the 4-character timestamp with its
sum, 64-character data blocks with their sums, an empty line. A scan with any bad sum, a wrong
length or a missing piece is dropped, and parsing resynchronises at the next echo line. The 24-bit
millisecond timestamp is unwrapped into a monotonic count.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import serial

TIMER_MODULO = 1 << 24  # the scanner's 24-bit millisecond timer (docs/SCIP.md 2.12)
SETUP_TIMEOUT_S = 5.0  # wall time allowed for one setup reply (a safety net, not a measurement)
GEOMETRY_KEYS = ("DMIN", "DMAX", "ARES", "AMIN", "AMAX", "AFRT", "SCAN")


class ScipError(RuntimeError):
    """The scanner did not answer as SCIP 2.0 says it must."""


def checksum(data: bytes) -> int:
    """The SCIP sum character: (sum of bytes) & 0x3F, plus 0x30 (docs/SCIP.md 1.2)."""
    return (sum(data) & 0x3F) + 0x30


def line_ok(line: bytes) -> bool:
    """Whether a data, timestamp or status line ends in the sum of the bytes before it."""
    return len(line) >= 2 and line[-1] == checksum(line[:-1])


def decode_values(data: bytes, chars: int) -> np.ndarray:
    """Big-endian 6-bit decoding of concatenated `chars`-character values (docs/SCIP.md 1.3)."""
    a = np.frombuffer(data, dtype=np.uint8).astype(np.int64) - 0x30
    a = a.reshape(-1, chars)
    shifts = 6 * np.arange(chars - 1, -1, -1, dtype=np.int64)
    return (a << shifts).sum(axis=1)


@dataclass(frozen=True)
class Geometry:
    """The PP fields a client needs (docs/SCIP.md 2.2)."""

    dmin_mm: int
    dmax_mm: int
    ares: int
    amin: int
    amax: int
    afrt: int
    scan_rpm: int

    def angles(self, first: int, last: int) -> np.ndarray:
        """Beam angles (rad, CCW, 0 = front) of steps first..last."""
        return (np.arange(first, last + 1) - self.afrt) * (2.0 * math.pi / self.ares)


@dataclass(frozen=True)
class Scan:
    """One complete, checked scan: the unwrapped timestamp (ms) and ranges (mm) per step."""

    stamp_ms: int
    ranges_mm: np.ndarray


class TimestampUnwrapper:
    """Turns the wrapping 24-bit timer into a monotonic millisecond count."""

    def __init__(self) -> None:
        self._last: int | None = None
        self._total = 0

    def __call__(self, raw: int) -> int:
        if self._last is None:
            self._total = raw
        else:
            self._total += (raw - self._last) % TIMER_MODULO
        self._last = raw
        return self._total


class ScanParser:
    """Feed bytes in, get complete scans out; anything malformed is dropped (`dropped` counts)."""

    def __init__(self, echo: bytes, first: int, last: int) -> None:
        self.echo = echo  # the MD echo with count 00 stays 00 for an unlimited stream
        self.expected = last - first + 1
        self.dropped = 0
        self._buf = bytearray()
        self._state = "echo"
        self._stamp = 0
        self._data: list[bytes] = []
        self._unwrap = TimestampUnwrapper()

    def feed(self, data: bytes) -> Iterator[Scan]:
        self._buf += data
        while True:
            nl = self._buf.find(b"\n")
            if nl < 0:
                return
            line = bytes(self._buf[:nl])
            del self._buf[: nl + 1]
            scan = self._line(line)
            if scan is not None:
                yield scan

    def _drop(self) -> None:
        self.dropped += 1
        self._state = "echo"
        self._data = []

    def _line(self, line: bytes) -> Scan | None:
        state = self._state
        # An echo starts a scan. It may end a longer line: a torn scan (no empty line) or line
        # noise runs straight into the next echo.
        if line.endswith(self.echo):
            if state != "echo":
                self.dropped += 1  # the scan in progress never ended
            self._data = []
            self._state = "status"
            return None
        if state == "echo":
            return None
        if state == "status":
            if line == b"99b":
                self._state = "stamp"
            elif line == b"00P":
                self._state = "ack_end"  # the MD acknowledgement
            else:
                self._drop()
            return None
        if state == "ack_end":
            if line:
                self._drop()
            else:
                self._state = "echo"
            return None
        if state == "stamp":
            if len(line) == 5 and line_ok(line):
                self._stamp = int(decode_values(line[:4], 4)[0])
                self._state = "data"
                self._data = []
            else:
                self._drop()
            return None
        # state == "data"
        if line:
            if len(line) > 65 or not line_ok(line):
                self._drop()
            else:
                self._data.append(line[:-1])
            return None
        self._state = "echo"
        payload = b"".join(self._data)
        self._data = []
        if len(payload) != 3 * self.expected:
            self.dropped += 1
            return None
        return Scan(self._unwrap(self._stamp), decode_values(payload, 3))


def open_link(link: str, timeout: float = SETUP_TIMEOUT_S) -> serial.SerialBase:
    """A serial device path, or `tcp:HOST:PORT` (an Ethernet scanner, default port 10940),
    both as a pyserial port (pyserial's `socket://` for TCP)."""
    if link.startswith("tcp:"):
        rest = link[4:].removeprefix("//")
        host, sep, port = rest.rpartition(":")
        if not sep:
            host, port = rest, "10940"
        return serial.serial_for_url(f"socket://{host or '127.0.0.1'}:{port}", timeout=timeout)
    return serial.Serial(link, baudrate=115200, timeout=timeout)


class ScipClient:
    """The horizontal scanner on a serial device (a pty in the harness) opened raw, or on
    `tcp:HOST:PORT`."""

    def __init__(self, path: str) -> None:
        self.port = open_link(path)
        # pyserial's socket:// counts "readable" as 1 waiting byte: read in big pieces there.
        self._chunk = 65536 if path.startswith("tcp:") else 0
        self.geometry: Geometry | None = None
        self.parser: ScanParser | None = None

    def fileno(self) -> int:
        return self.port.fileno()

    def _command(self, cmd: bytes) -> list[bytes]:
        """Send one command and return its reply lines after the echo (status first), skipping
        anything that comes before the echo (scans still in flight, docs/SCIP.md 2.4)."""
        self.port.write(cmd + b"\n")
        while True:
            line = self._readline()
            if line == cmd:
                break
        lines = []
        while True:
            line = self._readline()
            if not line:
                return lines
            lines.append(line)

    def _readline(self) -> bytes:
        raw = self.port.read_until(b"\n")
        if not raw.endswith(b"\n"):
            raise ScipError(f"no reply from the scanner within {SETUP_TIMEOUT_S:g} s")
        return raw[:-1]

    def start(self, rate_hz: float | None = None, *, switch_scip20: bool = False) -> Geometry:
        """Empty line, QT, PP, MD (docs/SCIP.md 6.1's sequence); returns the geometry.

        `switch_scip20` first sends `SCIP2.0` (a URG-04LX may start in SCIP 1.1; docs/SCIP.md 2.1:
        status `0` when it switches, `0Ee` when it already speaks 2.0; both are fine).
        MD covers AMIN..AMAX with cluster 1 and count 0 (unlimited); its skip gives `rate_hz`
        as nearly as the motor speed allows (SCAN rpm / 60 / (skip + 1), skip 0-9).
        """
        self.port.write(b"\n")
        if switch_scip20:
            status = self._command(b"SCIP2.0")
            if not status or status[0] not in (b"0", b"0Ee"):
                raise ScipError(f"SCIP2.0 answered {status[:1]!r}, expected 0 or 0Ee")
        status = self._command(b"QT")
        if not status or status[0] != b"00P":
            raise ScipError(f"QT answered {status[:1]!r}, expected 00P")
        reply = self._command(b"PP")
        if not reply or reply[0] != b"00P":
            raise ScipError(f"PP answered {reply[:1]!r}, expected 00P")
        fields: dict[str, int] = {}
        for line in reply[1:]:
            text, sep, _ = line.rpartition(b";")
            if not sep or line[-1] != checksum(text):
                raise ScipError(f"PP line {line!r} has a bad sum")
            key, _, value = text.decode("latin-1").partition(":")
            if key in GEOMETRY_KEYS:
                fields[key] = int(value.split("(")[0] or "0")
        missing = [k for k in GEOMETRY_KEYS if k not in fields]
        if missing:
            raise ScipError(f"PP reply lacks {', '.join(missing)}")
        g = Geometry(fields["DMIN"], fields["DMAX"], fields["ARES"], fields["AMIN"],
                     fields["AMAX"], fields["AFRT"], fields["SCAN"])
        self.geometry = g
        skip = 0
        if rate_hz is not None and g.scan_rpm > 0:
            skip = min(max(round(g.scan_rpm / 60.0 / rate_hz) - 1, 0), 9)
        echo = b"MD%04d%04d%02d%01d%02d" % (g.amin, g.amax, 1, skip, 0)
        self.parser = ScanParser(echo, g.amin, g.amax)
        self.port.timeout = 0  # from here on reads only take what is already there
        self.port.write(echo + b"\n")
        return g

    def read_available(self, *, drain: bool = False) -> Iterator[Scan]:
        """Parse whatever bytes are readable now; yields the complete scans among them.
        With `drain`, keeps reading until nothing is left (another link's backlog)."""
        assert self.parser is not None, "start() first"
        while True:
            n = self._chunk or self.port.in_waiting
            data = self.port.read(n if n else (0 if drain else 1))
            if data:
                yield from self.parser.feed(data)
            if not drain or not data:
                return

    def stop(self) -> None:
        """QT and close (best effort: the device may already be gone)."""
        try:
            self.port.write(b"QT\n")
            self.port.close()
        except (OSError, serial.SerialException):
            pass

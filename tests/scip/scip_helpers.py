"""Helpers for the SCIP tests: a device loop in a background thread, a pyserial client that
reads whole replies and checks their framing (docs/SCIP.md 1.1, 1.2), and an offline device."""

from __future__ import annotations

import time

import serial
from loop_thread import LoopThread  # noqa: F401 (the SCIP tests take it from here)

from emulators.loop import EventLoop, SimClock
from emulators.scip import ScipDevice
from emulators.scip.codec import Reply, parse_reply


class Client:
    """The client side of the pty, as a driver would open it."""

    def __init__(self, path: str, timeout: float = 1.0) -> None:
        self.s = serial.Serial(path, 115200, timeout=timeout)
        self._buf = bytearray()  # read in chunks: pyserial's read_until reads byte by byte

    def send(self, data: bytes) -> None:
        self.s.write(data)

    def read_line(self, timeout: float = 1.5) -> bytes:
        deadline = time.monotonic() + timeout
        while (i := self._buf.find(b"\n")) < 0:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no complete line, got {bytes(self._buf)!r}")
            self.s.timeout = left
            self._buf += self.s.read(max(1, self.s.in_waiting))
        line = bytes(self._buf[:i])
        del self._buf[: i + 1]
        return line

    def flush_input(self) -> None:
        """tcflush(TCIFLUSH), as urg_library and hokuyo_node do on open."""
        self.s.reset_input_buffer()
        self._buf.clear()

    def read_message(self, timeout: float = 1.5) -> bytes:
        """Lines up to and including the empty one, LFs kept."""
        out = []
        while True:
            line = self.read_line(timeout)
            out.append(line + b"\n")
            if not line and len(out) > 1:
                return b"".join(out)

    def reply(self, cmd: bytes, timeout: float = 1.5) -> Reply:
        """Send `cmd` + LF; skip (but check) scan messages of a running stream until its reply."""
        self.send(cmd + b"\n")
        while True:
            r = parse_reply(self.read_message(timeout))
            if r.echo == cmd:
                return r
            assert r.status == b"99", f"unexpected message {r!r} while waiting for {cmd!r}"

    def silent_for(self, wall_s: float) -> bool:
        if self._buf:
            return False
        self.s.timeout = wall_s
        self._buf += self.s.read(1)
        return not self._buf

    def close(self) -> None:
        self.s.close()


class Offline:
    """A device with no client and no loop: bytes in through `feed`, out into `out`, time moved
    by hand with `run(until)` (lockstep: every event in order, no sleeping)."""

    def __init__(self, model: str = "UTM-30LX", *, instant: bool = True, start: float = 0.0,
                 **kw) -> None:
        self.clock = SimClock(start)
        self.out: list[tuple[float, bytes]] = []
        self.dev = ScipDevice(model, self.clock, instant=instant,
                              sink=lambda d, t: self.out.append((t, d)), **kw)
        self.loop = EventLoop(self.clock, mode="lockstep")
        self.loop.add(self.dev)

    def ask(self, line: bytes) -> bytes:
        """The reply to one command, executed now (instant mode)."""
        n = len(self.out)
        self.dev.feed(line + b"\n")
        return b"".join(d for _, d in self.out[n:])

    def run(self, until: float) -> list[tuple[float, bytes]]:
        n = len(self.out)
        while True:
            t = self.dev.next_event_time()
            if t is None or t > until:
                break
            self.clock.now = max(self.clock.now, t)
            self.dev.advance(self.clock.now)
        self.clock.now = max(self.clock.now, until)
        return self.out[n:]

    def close(self) -> None:
        self.dev.close()
        self.loop.close()

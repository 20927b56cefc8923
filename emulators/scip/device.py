"""The emulated scanner: line assembly, the SCIP state, reply timing, streaming and the clock.

A `ScipDevice` is a `Device` of `emulators.loop`: it never reads the wall clock, it is told the
simulated time by the loop and tells the loop when its next event is due (a reply on the next scan
boundary, the next scan message, a scheduled fault). Its fds are its `PtyPort`'s.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from emulators.loop import SimClock
from emulators.pty import PtyPort
from emulators.scip import codec, commands
from emulators.scip.faults import Faults
from emulators.scip.models import ScannerModel, model_named
from emulators.scip.room import DefaultRoom, RangeSource
from emulators.scip.scan import ScanSampler, encode_scan, scan_block, scan_lines

EPS = 1e-9  # float slack when comparing simulated times to scan boundaries
MAX_LINE = 512  # a command line longer than this is cut (no real command comes close)
TM_REPLY_S = 0.001  # in time-adjust mode replies come in about 1 ms (docs/SCIP.md 5)

ScanHook = Callable[["ScipDevice", float], None]
# Revolutions from the n-th scan a stream takes (0 first, counted over the device's life) to the
# next it takes. None: the MD interval field's skip + 1 (docs/SCIP.md 2.12). A replay of a
# recording gives the logger's spacing instead: it kept one revolution in many, unevenly.
Revolutions = Callable[[int], int]


@dataclass
class Stream:
    """An MD/MS/ME request in progress (docs/SCIP.md 2.12)."""

    kind: str  # D, S or E
    echo: bytes  # the command line as sent; bytes 13:15 (the count) become the remaining scans
    start: int
    end: int
    cluster: int
    skip: int
    count: int  # 0: unlimited
    remaining: int  # scans still to send (count > 0 only)
    next_t0: float  # acquisition start of the next scan to send

    def echo_with_remaining(self) -> bytes:
        return self.echo[:13] + b"%02d" % self.remaining + self.echo[15:]


class ScipDevice:
    """One Hokuyo scanner on a pty. See the package docstring for the harness-facing API."""

    def __init__(
        self,
        model: ScannerModel | str,
        clock: SimClock,
        *,
        link: str | os.PathLike[str] | None = None,
        source: RangeSource | None = None,
        seed: int = 0,
        instant: bool = False,
        time_offset_ms: int = 0,
        on_scan_written: ScanHook | None = None,
        out_limit: int = 65536,
        baud: int | None = None,
        sink: Callable[[bytes, float], None] | None = None,
        revolutions: Revolutions | None = None,
    ) -> None:
        self.model = model_named(model) if isinstance(model, str) else model
        self.clock = clock
        self.instant = instant
        self.on_scan_written = on_scan_written
        self.sink = sink  # offline use (tests, replay): output goes here instead of the pty
        self.source = source if source is not None else DefaultRoom()
        self.rng = np.random.default_rng(seed)
        self.sampler = ScanSampler(self.model, self.source, self.rng)
        self.port = PtyPort(
            link,
            out_limit=out_limit,
            baud=baud,  # None over USB (CDC-ACM is not paced); a rate for an RS-232 URG-04LX
            on_bytes=self._on_bytes,
            on_disconnect=self._on_disconnect,
        )
        self.faults = Faults(self, seed)
        self.scans_sent = 0
        self.revolutions = revolutions
        self.stream_scans = 0  # scans streams have taken (sent, dropped or lost)
        self.last_scan_intact = True
        self.scans_dropped = 0
        self.commands_served = 0
        self._epoch = self.now  # phase of the motor: scan boundaries are epoch + k * period
        self._initial_offset_ms = time_offset_ms
        self.power_on(self.now)

    # --- state ----------------------------------------------------------------------------

    def power_on(self, now: float) -> None:
        """The state after power-up (and after USB re-enumeration, which power-cycles it)."""
        self.scip_version = "1.1" if self.model.starts_scip11 else "2.0"
        self.laser_on = False
        self.stream: Stream | None = None
        self.time_adjust = False
        self.bitrate = self.model.default_bitrate
        self.motor_level = 0
        self.high_sensitivity = False
        self.error_code: int | None = None
        self._timer_zero = now
        self.time_offset_ms = self._initial_offset_ms
        self._pending: list[tuple[float, bytes]] = []  # (due time, command line)
        self._line = bytearray()
        self._after_cr = False
        self.stalled_until = -math.inf

    @property
    def now(self) -> float:
        return self.clock.now

    @property
    def period_s(self) -> float:
        return self.model.period_s

    @property
    def streaming(self) -> bool:
        return self.stream is not None

    @property
    def remaining_scans(self) -> int | None:
        """Scans still to come in a counted stream; 0 for unlimited; None when not streaming."""
        if self.stream is None:
            return None
        return self.stream.remaining if self.stream.count else 0

    def timer_ms(self, t: float) -> int:
        """The 24-bit millisecond timer at simulated time `t` (docs/SCIP.md 5): RS zeroes it, it
        wraps at 2**24, and TM1, II TIME and scan timestamps all read it."""
        ms = math.floor((t - self._timer_zero) * 1000.0 + 1e-6)
        return (max(ms, 0) + self.time_offset_ms) % codec.TIMER_MODULO

    def reset_timer(self, now: float) -> None:
        self._timer_zero = now
        self.time_offset_ms = 0

    def next_boundary(self, t: float, *, strict: bool = True) -> float:
        """The first scan boundary after `t` (or at `t` when not `strict`)."""
        k = (t - self._epoch) / self.period_s
        n = math.floor(k + EPS) + 1 if strict else math.ceil(k - EPS)
        return self._epoch + n * self.period_s

    # --- streaming ------------------------------------------------------------------------

    def start_stream(
        self,
        kind: str,
        echo: bytes,
        start: int,
        end: int,
        cluster: int,
        skip: int,
        count: int,
        now: float,
    ) -> None:
        # The laser switches on by itself; the first scan is the sweep starting at the next
        # boundary, sent when it ends (scan data is sent at scan end, docs/SCIP.md 7.1).
        self.laser_on = True
        t0 = self.next_boundary(now, strict=False)
        self.stream = Stream(kind, echo, start, end, cluster, skip, count, count, t0)

    def stop_stream(self) -> None:
        self.stream = None

    def single_scan_lines(
        self, kind: str, start: int, end: int, size: int, now: float
    ) -> list[bytes]:
        """GD/GS/GE: the sweep that ended last, at or before `now`."""
        t0 = self.next_boundary(now, strict=True) - 2 * self.period_s
        return self._scan_lines(kind, t0, start, end, size)

    def _scan_lines(self, kind: str, t0: float, start: int, end: int, size: int) -> list[bytes]:
        return scan_lines(*self._scan_data(kind, t0, start, end, size))

    def _scan_data(self, kind: str, t0: float, start: int, end: int,
                   size: int) -> tuple[int, bytes]:
        """The timer value and the encoded data of the sweep that starts at `t0`."""
        dist, inten = self.sampler.revolution(t0)
        data = encode_scan(kind, dist, inten, start, end, size, self.model.dmin)
        return self.timer_ms(max(t0, self._timer_zero)), data

    def _send_scan(self, now: float) -> None:
        s = self.stream
        assert s is not None
        t0 = s.next_t0
        if s.count:
            s.remaining -= 1
        finished = s.count > 0 and s.remaining <= 0
        if finished:
            self.stream = None
            self.laser_on = False  # off again after `count` scans (docs/SCIP.md 2.12)
        else:
            revs = s.skip + 1 if self.revolutions is None else max(1, self.revolutions(self.stream_scans))
            s.next_t0 = t0 + revs * self.period_s
        self.stream_scans += 1
        if now < self.stalled_until:
            self.scans_dropped += 1  # stalled: the scan is lost, the count still runs down
            return
        if self.error_code is not None:
            # A malfunction during a stream: one message with the error status, then it stops.
            self.stream = None
            self.laser_on = False
            self.emit(codec.frame(s.echo_with_remaining(), b"%02d" % self.error_code), now)
            return
        block = scan_block(*self._scan_data(s.kind, t0, s.start, s.end, s.cluster))
        clean = codec.frame_block(s.echo_with_remaining(), b"99", block)
        msg = self.faults.filter_scan(clean, now)
        # Whether the client got the scan as measured: a corrupted or torn one is not a scan a
        # correct client answers (the harness's lockstep hold needs to know).
        self.last_scan_intact = msg == clean
        if msg is None:
            self.scans_dropped += 1
            return
        if not self.emit(msg, now):
            self.scans_dropped += 1  # no client, or its buffer is full (counted in the port too)
            return
        self.scans_sent += 1
        if self.on_scan_written is not None:
            self.on_scan_written(self, now)

    # --- bytes in ---------------------------------------------------------------------------

    def _on_bytes(self, data: bytes, now: float) -> None:
        for b in data:
            if b == 0:
                continue  # stray NULs (urg_node's "SCIP2.0\n\0", pitfall 3)
            if b in (0x0A, 0x0D):
                if b == 0x0A and self._after_cr:
                    self._after_cr = False  # CRLF is one terminator
                    continue
                self._after_cr = b == 0x0D
                self._end_line(now)
                continue
            self._after_cr = False
            if len(self._line) < MAX_LINE:
                self._line.append(b)
        if self.instant:
            self._run_due(now)

    def _end_line(self, now: float) -> None:
        line = bytes(self._line)
        self._line.clear()
        if not line:
            return  # an empty command line is ignored (urg_library sends one, pitfall 3)
        if self.instant:
            due = now
        elif self.time_adjust:
            due = now + TM_REPLY_S
        else:
            due = self.next_boundary(now)  # about one scan period later (docs/SCIP.md 5)
        if self._pending:
            due = max(due, self._pending[-1][0])
        self._pending.append((due, line))

    def _on_disconnect(self, now: float) -> None:
        # A client that goes away stops the stream, so the next one is not flooded (pitfall 1).
        self.stop_stream()
        self.laser_on = False
        self._pending.clear()
        self._line.clear()
        self._after_cr = False

    def emit(self, data: bytes, now: float) -> bool:
        """Bytes to the client: the pty, or `sink` when one is set. False if they were dropped."""
        if self.sink is not None:
            self.sink(data, now)
            return True
        return self.port.write(data, now)

    def feed(self, data: bytes, now: float | None = None) -> None:
        """Bytes from the client without a pty (tests, replay); the pty path calls the same."""
        self._on_bytes(data, self.now if now is None else now)

    # --- the loop's Device protocol ---------------------------------------------------------------

    def next_event_time(self) -> float | None:
        # The earliest of the next scan, fault, reply and paced output (the loop asks often).
        best = None if self.stream is None else self.stream.next_t0 + self.model.period_s
        for t in (self.faults.next_time(),
                  max(self._pending[0][0], self.stalled_until) if self._pending else None,
                  self.port.next_event_time()):
            if t is not None and (best is None or t < best):
                best = t
        return best

    def _next_scan_time(self) -> float | None:
        return None if self.stream is None else self.stream.next_t0 + self.period_s

    def advance(self, now: float) -> None:
        self._run_due(now)
        self.port.advance(now)

    def _run_due(self, now: float) -> None:
        # Everything due by `now`, oldest first; at one instant faults, then the scan that ends
        # on this boundary, then replies (a QT's reply follows the scan already in flight).
        while True:
            ft = self.faults.next_time()
            st = self._next_scan_time()
            rt = max(self._pending[0][0], self.stalled_until) if self._pending else None
            cands = [(t, i) for i, t in enumerate((ft, st, rt)) if t is not None and t <= now + EPS]
            if not cands:
                return
            t, which = min(cands)
            if which == 0:
                self.faults.run_due(t)
            elif which == 1:
                self._send_scan(t)
            else:
                _, line = self._pending.pop(0)
                self.commands_served += 1
                self.emit(commands.execute(self, line, t), t)

    def selector_events(self) -> list[tuple[int, int]]:
        return self.port.selector_events()

    def on_ready(self, fd: int, events: int, now: float) -> None:
        self.port.on_ready(fd, events, now)

    def poll_connection(self, now: float) -> None:
        self.port.poll_connection(now)

    def close(self) -> None:
        """Close the pty and remove the link."""
        self.port.close()

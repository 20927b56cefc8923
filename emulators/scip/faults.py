"""Fault injection at the byte level, scheduled on simulated time (docs/METHOD.md section 6).

`device.faults` is a `Faults`; each method takes `at` (simulated seconds; None = now) and runs
from the device's own event schedule, so a fault lands at the same instant in every timing mode.
Every fault that fires is appended to `log` for the recorder.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from emulators.scip import codec
from emulators.scip.context import FaultTarget
from emulators.timeline import Timeline

EPS = 1e-9  # float slack of a fault's time (as the device's scan boundaries have)
HEAD_LINES = 3  # echo, status, timestamp: the data lines of a scan message follow them
# Scan messages whose structure is wrong (every line's own sum still right): what a client's
# framing must survive. See `malformed`.
MALFORMED_SHAPES = ("status_only", "missing_data_line", "no_timestamp", "cut_at_line",
                    "joined_echoes")


@dataclass(frozen=True)
class FaultEvent:
    t: float
    name: str
    detail: str


class Faults:
    def __init__(self, device: FaultTarget, seed: int = 0) -> None:
        self.dev = device
        self.rng = np.random.default_rng([seed, 0x5C1F])  # its own stream: noise stays the same
        self.log: list[FaultEvent] = []
        # Each fault lands on its own instant, whatever time the device runs it at.
        self.timeline = Timeline(EPS, stamp="due")
        self.drop_pending = 0
        self.corrupt_pending = 0
        self.corrupt_lines = 1
        self.corrupt_chars = 1
        self.tear_pending = 0
        self.malform_pending: list[str] = []
        self.drop_until = float("-inf")

    # --- scheduling --------------------------------------------------------------------------

    def _schedule(
        self, at: float | None, name: str, detail: str, fn: Callable[[float], None]
    ) -> None:
        def fire(t: float) -> None:
            self.log.append(FaultEvent(t, name, detail))
            fn(t)

        self.timeline.at(self.dev.now if at is None else at, fire, name)

    def next_time(self) -> float | None:
        return self.timeline.next_time()

    def run_due(self, now: float) -> None:
        self.timeline.run_due(now)

    # --- the faults ----------------------------------------------------------------------------

    def drop_scans(self, n: int = 1, *, at: float | None = None) -> None:
        """The next `n` scan messages are lost (the remaining-scans count still runs down)."""
        self._schedule(at, "drop_scans", str(n), lambda t: self._add("drop_pending", n))

    def drop_for(self, duration: float, *, at: float | None = None) -> None:
        """Every scan message due in the next `duration` s is lost: a gap of that length in the
        data, whatever the scan rate (the stream itself runs on, as `drop_scans` leaves it)."""

        def fire(t: float) -> None:
            self.drop_until = max(self.drop_until, t + duration)

        self._schedule(at, "drop_for", f"{duration}", fire)

    def corrupt_next(self, n: int = 1, *, at: float | None = None, lines: int = 1,
                     chars: int = 1) -> None:
        """The next `n` scan messages each carry `lines` data lines with `chars` characters
        changed, as line noise changes them: the data is wrong and each such line's sum no longer
        matches (one changed character always breaks it), so only a client that checks sums can
        tell."""

        def fire(t: float) -> None:
            self.corrupt_lines = max(1, lines)
            self.corrupt_chars = max(1, chars)
            self._add("corrupt_pending", n)

        self._schedule(at, "corrupt_next", f"{n} x {lines} x {chars}", fire)

    def tear_next(self, n: int = 1, *, at: float | None = None) -> None:
        """The next `n` scan messages stop in the middle of a data line (no empty line)."""
        self._schedule(at, "tear_next", str(n), lambda t: self._add("tear_pending", n))

    def malform_next(self, n: int = 1, shape: str = "status_only", *, at: float | None = None) -> None:
        """The next `n` scan messages arrive with the structure `shape` (MALFORMED_SHAPES)."""
        if shape not in MALFORMED_SHAPES:
            raise ValueError(f"malformed shape {shape!r}: expected one of {', '.join(MALFORMED_SHAPES)}")
        self._schedule(at, "malform_next", f"{n} x {shape}",
                       lambda t: self.malform_pending.extend([shape] * n))

    def insert_garbage(self, data: bytes | int = 16, *, at: float | None = None) -> None:
        """Write `data` (or that many random bytes) between messages, as line noise would."""
        blob = (
            data
            if isinstance(data, bytes)
            else self.rng.integers(0, 256, data).astype(np.uint8).tobytes()
        )
        self._schedule(at, "insert_garbage", blob.hex(), lambda t: self.dev.emit(blob, t))

    def stall(self, duration: float, *, at: float | None = None) -> None:
        """No output for `duration` s: scans due meanwhile are lost, replies wait until after."""

        def fire(t: float) -> None:
            self.dev.stalled_until = max(self.dev.stalled_until, t + duration)

        self._schedule(at, "stall", f"{duration}", fire)

    def disconnect(self, duration: float, *, at: float | None = None) -> None:
        """USB unplug: the pty and link vanish; after `duration` s a new pty appears at the same
        link and the device starts again from power-on (re-enumeration power-cycles it)."""
        if not duration > 0:
            # The new master may reuse the old fd number; the loop must see the fd go away in
            # between, or it would not register the new one with its selector.
            raise ValueError(f"disconnect duration {duration!r}: expected > 0 s")

        def replug(t: float) -> None:
            self.dev.port.replug()
            self.dev.power_on(t)

        def unplug(t: float) -> None:
            self.dev.port.unplug(t)
            self.dev.stop_stream()
            self._schedule(t + duration, "replug", "", replug)

        self._schedule(at, "disconnect", f"{duration}", unplug)

    def enter_error(
        self, code: int = 50, *, at: float | None = None, duration: float | None = None
    ) -> None:
        """Hardware trouble (status 50-97, docs/SCIP.md 2.11/2.12): a running stream ends with one
        message carrying `code`, data commands answer `code`, BM answers 01, II STAT says so."""
        if not 21 <= code <= 97:
            raise ValueError(f"error status {code}: expected 21..97")

        def fire(t: float) -> None:
            self.dev.error_code = code
            if duration is not None:
                self.clear_error(at=t + duration)

        self._schedule(at, "enter_error", str(code), fire)

    def clear_error(self, *, at: float | None = None) -> None:
        self._schedule(at, "clear_error", "", lambda t: setattr(self.dev, "error_code", None))

    def jump_time(self, ms: int, *, at: float | None = None) -> None:
        """The timer jumps by `ms` (negative: backwards); TM1, II and scans all see it."""

        def fire(t: float) -> None:
            self.dev.time_offset_ms += ms

        self._schedule(at, "jump_time", str(ms), fire)

    def _add(self, counter: str, n: int) -> None:
        setattr(self, counter, getattr(self, counter) + n)

    # --- applied to each scan message ----------------------------------------------------------

    def filter_scan(self, msg: bytes, now: float | None = None) -> bytes | None:
        """The scan message as it goes out at `now`: None if dropped, else possibly corrupted or
        torn."""
        if now is not None and now < self.drop_until:
            return None
        if self.drop_pending:
            self.drop_pending -= 1
            return None
        if self.malform_pending:
            return malformed(msg, self.malform_pending.pop(0))
        if self.corrupt_pending or self.tear_pending:
            lines = msg.split(b"\n")
            data = range(HEAD_LINES, len(lines) - 2)  # the data lines (before the two LFs)
            if len(data) == 0:
                return msg
            k = int(self.rng.choice(data))
            if self.corrupt_pending:
                self.corrupt_pending -= 1
                n = min(self.corrupt_lines, len(data))
                for j in self.rng.choice(np.asarray(data), size=n, replace=False):
                    line = bytearray(lines[int(j)])
                    if len(line) < 2:
                        continue
                    # Data characters, not the sum; the first one changed alone would break the
                    # sum, and more must not happen to restore it, so the sum is checked again.
                    k = min(self.corrupt_chars, len(line) - 1)
                    for pos in self.rng.choice(len(line) - 1, size=k, replace=False):
                        line[pos] = ((line[pos] - 0x30 + 1 + int(self.rng.integers(0, 63))) & 0x3F) + 0x30
                    if codec.checksum(bytes(line[:-1])) == line[-1:]:
                        line[-1] = ((line[-1] - 0x30 + 1) & 0x3F) + 0x30  # never a line that passes
                    lines[int(j)] = bytes(line)
                msg = b"\n".join(lines)
            if self.tear_pending:
                self.tear_pending -= 1
                offset = sum(len(x) + 1 for x in lines[:k]) + len(lines[k]) // 2
                msg = msg[:offset]
        return msg


def malformed(msg: bytes, shape: str) -> bytes:
    """A scan message (echo, status, timestamp, data lines, then an empty line) with its
    structure broken as `shape` says, each remaining line intact:

    - status_only: the echo and the status, then the empty line (no timestamp, no data);
    - missing_data_line: one data line left out (the values no longer add up to the request);
    - no_timestamp: the timestamp line left out;
    - cut_at_line: the message stops after a whole line, half way through the data, with no
      empty line (the next message's echo follows at once);
    - joined_echoes: an echo with nothing after it, run into the whole message.
    """
    lines = msg.split(b"\n")
    head, data = lines[:HEAD_LINES], lines[HEAD_LINES:-2]
    if shape == "status_only":
        return b"\n".join(head[:2]) + b"\n\n"
    if shape == "missing_data_line":
        kept = data[: len(data) // 2] + data[len(data) // 2 + 1:]
        return b"\n".join(head + kept) + b"\n\n"
    if shape == "no_timestamp":
        return b"\n".join(head[:2] + data) + b"\n\n"
    if shape == "cut_at_line":
        return b"\n".join(head + data[: len(data) // 2]) + b"\n"
    if shape == "joined_echoes":
        return head[0] + b"\n" + msg
    raise ValueError(f"malformed shape {shape!r}: expected one of {', '.join(MALFORMED_SHAPES)}")

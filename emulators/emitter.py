"""Output on its own schedule: a thread that writes prepared bytes at their wall-clock instants.

In the realtime modes the event loop runs a little ahead of the wall (`EventLoop.lead_s`): a scan
is measured and encoded, a telemetry message packed, before its time, and handed here with the
simulated instant it belongs to. The emitter turns that into a wall deadline (`wall_at`, the
loop's own mapping), sleeps to just before it (an absolute deadline, so lateness never adds
up), spins the last stretch and writes. When bytes leave then depends on the clock, not on what
else the loop was doing at the time.

Why each piece is here:
- a thread, not a process: the pty masters stay in one process, so a port that closes is closed
  for the emitter too (a duplicate held by another process would keep the client's end alive);
- the interpreter lock: a thread that wakes at its deadline waits for the lock as long as the
  switch interval (5 ms by default), so while an emitter runs the interval is SWITCH_INTERVAL_S;
- garbage collection: a full collection holds the lock for tens of milliseconds over the
  harness's heap, so what exists when the first emitter starts is frozen (`gc.freeze`) and
  collections walk only what is new;
- nothing is allocated between waking and writing: the item holds the bytes and the descriptor;
- per port, items go out in the order they were handed over and never before an earlier one;
  a write the client's buffer cannot take whole keeps its rest at the head of that port's line,
  and the rest goes as the descriptor becomes writable.

Thread safety: `submit`, `pending_bytes`, `discard` and `finish` are called from the loop's
thread; every write happens under the same lock, so after `finish(key)` the descriptor is never
touched again and its owner may close it.
"""

from __future__ import annotations

import ctypes
import errno
import gc
import heapq
import os
import select
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from emulators.loop import EventLoop
    from emulators.pty import PtyPort

# Wall seconds the loop runs ahead of the clock in the realtime modes: enough for a step of the
# plant, both scans and the recording at one instant on a busy machine.
LEAD_S = 0.010
SPIN_NS = 150_000  # the last stretch before a deadline is spun, not slept
SWITCH_INTERVAL_S = 0.0002
_PR_SET_TIMERSLACK = 29  # prctl(2): this thread's timer slack, in ns (default 50 us)

Written = Callable[[Hashable, bytes, int], None]  # key, the bytes, monotonic_ns after writing


@dataclass
class _Line:
    """One port's output waiting for its time: (deadline ns, data), oldest first."""

    fd: int
    items: deque[tuple[int, bytes]] = field(default_factory=deque)
    pending: int = 0  # bytes handed over and not yet written
    last_deadline: int = 0
    blocked: bool = False  # the head did not fit: wait for the descriptor to be writable
    dropped: int = 0  # bytes lost because the client went away mid-write
    written: int = 0


class Emitter:
    """Writes each port's bytes at the wall instant of the simulated time they were handed
    over with. `wall_at(t)` maps simulated seconds to `time.monotonic` seconds."""

    def __init__(self, wall_at: Callable[[float], float], *, spin_ns: int = SPIN_NS,
                 on_written: Written | None = None) -> None:
        self._wall_at = wall_at
        self.spin_ns = spin_ns
        self.on_written = on_written  # benchmarks: when each write returned, in this thread
        self._lock = threading.Lock()
        self._lines: dict[Hashable, _Line] = {}
        self._heap: list[tuple[int, int, Hashable]] = []  # (deadline ns, order, key)
        self._order = 0
        self._target = 0  # the deadline the thread sleeps towards (0: none)
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._stopping = False
        self._thread: threading.Thread | None = None
        self.late_ns_max = 0  # the latest a write went out after its deadline

    # --- the loop's side ---------------------------------------------------------------------

    def start(self) -> Emitter:
        if self._thread is None:
            _tune_interpreter(+1)
            self._thread = threading.Thread(target=self._run, name="emitter", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        """End the thread (what still waits is dropped; ports `finish` theirs first)."""
        thread, self._thread = self._thread, None
        if thread is None:
            return
        with self._lock:
            self._stopping = True
        self._wake()
        thread.join()
        _tune_interpreter(-1)
        for fd in (self._wake_r, self._wake_w):
            os.close(fd)
        self._wake_r = self._wake_w = -1

    @property
    def running(self) -> bool:
        return self._thread is not None

    def submit(self, key: Hashable, fd: int, data: bytes, now: float) -> None:
        """Write `data` to `fd` at the wall instant of simulated time `now`, after everything
        handed over for `key` before it."""
        deadline = int(self._wall_at(now) * 1e9)
        with self._lock:
            line = self._lines.get(key)
            if line is None:
                line = self._lines[key] = _Line(fd)
            line.fd = fd
            deadline = max(deadline, line.last_deadline)
            line.last_deadline = deadline
            line.items.append((deadline, data))
            line.pending += len(data)
            if len(line.items) == 1:
                self._push(deadline, key)
            wake = self._target == 0 or deadline < self._target
        if wake:
            self._wake()

    def pending_bytes(self, key: Hashable) -> int:
        with self._lock:
            line = self._lines.get(key)
            return 0 if line is None else line.pending

    def dropped_bytes(self, key: Hashable) -> int:
        with self._lock:
            line = self._lines.get(key)
            return 0 if line is None else line.dropped

    def discard(self, key: Hashable) -> int:
        """Drop what waits for `key` (its client went away: stale bytes must not reach the
        next one); how many bytes that was."""
        with self._lock:
            line = self._lines.get(key)
            if line is None:
                return 0
            n = line.pending
            line.items.clear()
            line.pending = 0
            line.blocked = False
            return n

    def finish(self, key: Hashable) -> None:
        """Write what waits for `key` now, as far as the descriptor takes it, and forget the
        descriptor: its owner is about to close it."""
        with self._lock:
            line = self._lines.get(key)
            if line is None:
                return
            while line.items and self._write_head(key, line):
                pass
            line.dropped += line.pending  # what the descriptor would not take now
            line.items.clear()
            line.pending = 0
            line.blocked = False
            line.fd = -1  # never written again (a new descriptor comes with the next submit)

    # --- the thread --------------------------------------------------------------------------

    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b"\0")
        except (BlockingIOError, OSError):
            pass  # the pipe is full (the thread will wake anyway) or the emitter stopped

    def _push(self, deadline: int, key: Hashable) -> None:
        self._order += 1
        heapq.heappush(self._heap, (deadline, self._order, key))

    def _run(self) -> None:
        _fine_timer_slack()
        clock = time.monotonic_ns  # the loop's wall clock, in ns
        while True:
            with self._lock:
                if self._stopping:
                    return
                due = self._heap[0][0] if self._heap else 0
                self._target = due
                blocked = [ln.fd for ln in self._lines.values() if ln.blocked and ln.items]
            now = clock()
            wait = None if due == 0 else max(0.0, (due - self.spin_ns - now) / 1e9)
            if wait is None or wait > 0 or blocked:
                readable, writable, _ = select.select([self._wake_r], blocked, [], wait)
                if readable:
                    _drain(self._wake_r)
                if writable:
                    self._unblock(writable)
                if readable or (due and clock() < due - self.spin_ns):
                    continue  # new work, or a wake before time: look again
            if due:
                while clock() < due:
                    pass
                self._write_due(clock)

    def _unblock(self, fds: list[int]) -> None:
        with self._lock:
            for key, line in self._lines.items():
                if line.blocked and line.fd in fds:
                    line.blocked = False
                    if line.items:
                        self._push(line.items[0][0], key)

    def _write_due(self, clock: Callable[[], int]) -> None:
        with self._lock:
            now = clock()
            while self._heap and self._heap[0][0] <= now:
                deadline, _, key = heapq.heappop(self._heap)
                line = self._lines.get(key)
                if line is None or not line.items or line.blocked or line.items[0][0] != deadline:
                    continue  # finished, discarded or waiting to be writable meanwhile
                if self._write_head(key, line):
                    self.late_ns_max = max(self.late_ns_max, clock() - deadline)
                    if line.items:
                        self._push(line.items[0][0], key)

    def _write_head(self, key: Hashable, line: _Line) -> bool:
        """Write the head item of `line` (under the lock); whether it went out whole."""
        deadline, data = line.items[0]
        try:
            n = os.write(line.fd, data)
        except BlockingIOError:
            n = 0
        except OSError as e:
            if e.errno not in (errno.EIO, errno.EBADF):
                raise
            line.items.popleft()  # the client is gone: these bytes reach nobody
            line.pending -= len(data)
            line.dropped += len(data)
            return False
        if self.on_written is not None and n:
            self.on_written(key, data[:n], time.monotonic_ns())
        line.written += n
        line.pending -= n
        if n < len(data):
            line.items[0] = (deadline, data[n:])
            line.blocked = True
            return False
        line.items.popleft()
        return True


def pace(loop: EventLoop, ports: Iterable[PtyPort], lead_s: float = LEAD_S) -> Emitter:
    """Realtime modes: `ports` write through one started emitter, and `loop` runs `lead_s`
    ahead of the wall so that what they write is ready before its time."""
    if loop.mode == "lockstep":
        raise ValueError("lockstep has no wall time to keep: pace only realtime modes")
    emitter = Emitter(loop.wall_at).start()
    for port in ports:
        port.emitter = emitter
    loop.lead_s = lead_s
    return emitter


def unpace(loop: EventLoop, ports: Iterable[PtyPort], emitter: Emitter) -> None:
    """Back to writing from the loop at the instant it gets to each write (what waits goes out
    now), and the emitter's thread ended."""
    for port in ports:
        emitter.finish(port)
        port.emitter = None
    loop.lead_s = 0.0
    emitter.stop()


def _drain(fd: int) -> None:
    try:
        while os.read(fd, 4096):
            pass
    except (BlockingIOError, OSError):
        pass


def _fine_timer_slack() -> None:
    """Wake-ups of this thread 1 us after their time instead of Linux's default 50 us slack
    (prctl needs no privilege; elsewhere nothing changes)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_TIMERSLACK, 1000, 0, 0, 0)
    except (OSError, AttributeError):
        pass


_tuning = {"emitters": 0, "switch_interval": 0.0}
_tuning_lock = threading.Lock()


def _tune_interpreter(delta: int) -> None:
    """While any emitter runs: a short switch interval, and the heap that existed when the first
    started frozen out of garbage collection (see the module docstring)."""
    with _tuning_lock:
        before = _tuning["emitters"]
        _tuning["emitters"] = before + delta
        if before == 0 and delta > 0:
            _tuning["switch_interval"] = sys.getswitchinterval()
            sys.setswitchinterval(SWITCH_INTERVAL_S)
            gc.collect()
            gc.freeze()
        elif _tuning["emitters"] == 0 and delta < 0:
            sys.setswitchinterval(_tuning["switch_interval"])
            gc.unfreeze()

"""Output on its own schedule: a thread that writes prepared bytes at their wall-clock instants.

In the realtime modes the event loop runs a little ahead of the wall (`EventLoop.lead_s`): a scan
is measured and encoded, a telemetry message packed, before its time, and handed here with the
simulated instant it belongs to. The emitter turns that into a wall deadline (`wall_at`, the
loop's own mapping) and writes it then (`pacewrite.write_at`: an absolute-deadline sleep, a
short spin, the write). When bytes leave then depends on the clock, not on what else the loop
was doing at the time.

Why each piece is here:
- a thread, not a process: the pty masters stay in one process, so a port that closes is closed
  for the emitter too (a duplicate held by another process would keep the client's end alive);
- the interpreter lock: the native writer sleeps, spins and writes without it; the switch
  interval is shortened while an emitter runs, for the Python stand-in and for the hand-over;
- garbage collection: a full collection walks the whole heap with the lock held, so what
  exists when the first emitter starts is frozen (`gc.freeze`) and collections walk what is new;
- nothing is allocated between waking and writing; what is due at one instant, on every port,
  goes out in one call, in the order it was handed over;
- per port, items go out in order and never before an earlier one; a write the client's buffer
  cannot take whole keeps its rest at the head of that port's line, written as the descriptor
  becomes writable.

`submit`, `pending_bytes`, `discard` and `finish` are called from the loop's thread. After
`finish(key)` the descriptor is never written again, so its owner may close it.
"""

from __future__ import annotations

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
from typing import TYPE_CHECKING, Protocol

from emulators import pacewrite, ptyworkers

if TYPE_CHECKING:
    from emulators.loop import EventLoop

# Wall seconds the loop runs ahead of the clock in the realtime modes: enough for a step of the
# plant, both scans and the recording at one instant on a busy machine.
LEAD_S = 0.015
SPIN_NS = 100_000  # the last stretch before a deadline is spun, not slept
COMMIT_NS = 2_000_000  # this long before a deadline the thread hands the write to `write_at`
SWITCH_INTERVAL_S = 0.0002
BUSY = -1  # `Emitter._target` while the thread is writing
# SCHED_FIFO priorities where the machine permits them: the emitter's thread by default
# (`HIL_EMITTER_PRIORITY=normal` declines), the loop's thread only when asked
# (`HIL_LOOP_PRIORITY=fifo`: it then takes the CPU it needs from normal work, the navigator's
# included). The emitter is above the loop, so it preempts it at a deadline, and above the
# kernel's pty workers when those are raised (emulators/ptyworkers.py).
EMITTER_PRIORITY, LOOP_PRIORITY = 3, 1

Written = Callable[[Hashable, bytes, int], None]  # key, the bytes, monotonic_ns after writing


@dataclass
class _Line:
    """One port's output waiting for its time: [deadline ns, data], oldest first."""

    fd: int
    items: deque[list] = field(default_factory=deque)
    pending: int = 0  # bytes handed over and not yet written
    last_deadline: int = 0
    blocked: bool = False  # the head did not fit: wait for the descriptor to be writable
    dropped: int = 0  # bytes lost: the client went away, or the port closed before their time


class Emitter:
    """Writes each port's bytes at the wall instant of the simulated time they were handed
    over with. `wall_at(t)` maps simulated seconds to `time.monotonic` seconds."""

    def __init__(self, wall_at: Callable[[float], float], *, spin_ns: int = SPIN_NS) -> None:
        self._wall_at = wall_at
        self.spin_ns = spin_ns
        self.on_written: Written | None = None  # benchmarks: as each write returned (its thread)
        self._cond = threading.Condition(threading.Lock())
        self._lines: dict[Hashable, _Line] = {}
        self._heap: list[tuple[int, int, Hashable]] = []  # (deadline ns, order, key)
        self._order = 0
        # What the thread waits for: a deadline (ns), 0 for nothing (it sleeps until woken), or
        # BUSY while it writes (it looks at the queue again after). A submit wakes it only if
        # it would otherwise miss the new item: every wake of a thread in SCHED_FIFO preempts
        # the loop's thread, which on a busy machine then waits for a CPU again.
        self._target = 0
        self._inflight: list[tuple[Hashable, list]] = []  # handed to write_at, not yet settled
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._stopping = False
        self._thread: threading.Thread | None = None
        self.priority = "normal"  # the thread's scheduling once it runs (pacewrite.prepare_thread)
        self.loop_priority = "normal"  # the loop's thread, while paced (`pace`)
        self.pty_workers = ptyworkers.Raised()  # the kernel's pty workers, raised by `pace`
        self.native = pacewrite.NATIVE
        self.late_ns_max = 0  # the latest a write went out after its deadline
        self.error: BaseException | None = None  # what ended the thread, if it failed

    # --- the loop's side ---------------------------------------------------------------------

    def start(self) -> Emitter:
        if self._thread is None:
            _tune_interpreter(+1)
            ready = threading.Event()
            self._thread = threading.Thread(target=self._run, args=(ready,), name="emitter",
                                            daemon=True)
            self._thread.start()
            ready.wait()  # `priority` says what the thread got from here on
        return self

    def stop(self) -> None:
        """End the thread; what still waits is dropped (ports `finish` theirs first)."""
        thread, self._thread = self._thread, None
        if thread is None:
            return
        with self._cond:
            self._stopping = True
        self._wake()
        thread.join()
        _tune_interpreter(-1)
        os.close(self._wake_r)
        os.close(self._wake_w)
        if self.loop_priority != "normal":
            pacewrite.normal_thread()  # called from the loop's thread, which `pace` raised
            self.loop_priority = "normal"
        self.pty_workers.restore()

    @property
    def running(self) -> bool:
        return self._thread is not None

    def submit(self, key: Hashable, fd: int, data: bytes, now: float) -> None:
        """Write `data` to `fd` at the wall instant of simulated time `now`, after everything
        handed over for `key` before it."""
        if self.error is not None:
            raise RuntimeError(f"the emitter's thread failed: {self.error!r}") from self.error
        deadline = int(self._wall_at(now) * 1e9)
        with self._cond:
            line = self._lines.get(key)
            if line is None:
                line = self._lines[key] = _Line(fd)
            line.fd = fd
            deadline = max(deadline, line.last_deadline)
            line.last_deadline = deadline
            line.pending += len(data)
            last = line.items[-1] if line.items else None
            if last is not None and last[0] == deadline and not self._is_inflight(last):
                last[1] += data  # one write per port per instant, as OutputBatch does
                return
            line.items.append([deadline, data])
            if len(line.items) == 1:
                self._push(deadline, key)
            wake = self._target == 0 or BUSY < deadline < self._target
        if wake:
            self._wake()

    def pending_bytes(self, key: Hashable) -> int:
        with self._cond:
            line = self._lines.get(key)
            return 0 if line is None else line.pending

    def dropped_bytes(self, key: Hashable) -> int:
        with self._cond:
            line = self._lines.get(key)
            return 0 if line is None else line.dropped

    def discard(self, key: Hashable) -> int:
        """Drop what waits for `key` (its client went away: stale bytes must not reach the
        next one); how many bytes that was."""
        with self._cond:
            line = self._lines.get(key)
            if line is None:
                return 0
            n = line.pending
            line.items.clear()
            line.pending = 0
            line.blocked = False
            line.last_deadline = 0  # the next client's bytes wait for nothing of the last one's
            return n

    def finish(self, key: Hashable) -> None:
        """Write what waits for `key` now, as far as the descriptor takes it, and forget the
        descriptor: its owner is about to close it."""
        with self._cond:
            line = self._lines.get(key)
            if line is None:
                return
            while any(k == key for k, _ in self._inflight):
                self._cond.wait()
            while line.items and line.fd >= 0:
                item = line.items[0]
                try:
                    n = os.write(line.fd, item[1])
                except OSError:
                    break
                line.pending -= n
                if n < len(item[1]):
                    break
                line.items.popleft()
            line.dropped += line.pending
            line.items.clear()
            line.pending = 0
            line.blocked = False
            line.last_deadline = 0
            line.fd = -1  # never written again (a new descriptor comes with the next submit)

    # --- the thread --------------------------------------------------------------------------

    def _is_inflight(self, item: list) -> bool:
        return any(it is item for _, it in self._inflight)

    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b"\0")
        except OSError:
            pass  # the pipe is full (the thread wakes anyway) or the emitter stopped

    def _push(self, deadline: int, key: Hashable) -> None:
        self._order += 1
        heapq.heappush(self._heap, (deadline, self._order, key))

    def _take_due(self, now: int) -> int:
        """Under the lock: the next deadline; if it is within COMMIT_NS, every port's head item
        due at it is moved to `_inflight`."""
        while self._heap:
            deadline, _, key = self._heap[0]
            line = self._lines.get(key)
            if line is None or not line.items or line.blocked or line.items[0][0] != deadline:
                heapq.heappop(self._heap)  # finished, discarded or blocked meanwhile
                continue
            if deadline - now > COMMIT_NS:
                return deadline
            heapq.heappop(self._heap)
            self._inflight.append((key, line.items[0]))
            if self._heap and self._heap[0][0] == deadline:
                continue
            return deadline
        return 0

    def _run(self, ready: threading.Event) -> None:
        self.priority = pacewrite.prepare_thread(
            EMITTER_PRIORITY, os.environ.get("HIL_EMITTER_PRIORITY", "fifo"))
        ready.set()
        try:
            self._serve()
        except BaseException as e:  # noqa: BLE001 - handed to the loop's next submit
            self.error = e

    def _serve(self) -> None:
        while True:
            with self._cond:
                if self._stopping:
                    return
                now = time.monotonic_ns()
                deadline = self._take_due(now)
                batch = [(self._lines[k].fd, item[1]) for k, item in self._inflight]
                self._target = BUSY if batch else deadline
                blocked = [ln.fd for ln in self._lines.values() if ln.blocked and ln.items]
            if batch:
                results, done = pacewrite.write_at(batch, deadline, self.spin_ns)
                self._settle(results, done, deadline)
                continue
            # poll, not select: descriptors of a busy process may be beyond select's 1024. Its
            # millisecond timeout rounds down: an early wake only looks again.
            wait_ms = -1 if deadline == 0 else max(0, (deadline - COMMIT_NS - now) // 1_000_000)
            poller = select.poll()
            poller.register(self._wake_r, select.POLLIN)
            for fd in blocked:
                poller.register(fd, select.POLLOUT)
            ready = poller.poll(wait_ms)
            if any(fd == self._wake_r for fd, _ in ready):
                _drain(self._wake_r)
            writable = [fd for fd, ev in ready if fd != self._wake_r and ev & select.POLLOUT]
            if writable:
                self._unblock(writable)
            # Hung up or failed and not writable: the client is gone, so what waits is dropped
            # (trying again would spin; the port sees the hang-up too and starts afresh).
            gone = [fd for fd, ev in ready if fd != self._wake_r and not ev & select.POLLOUT]
            if gone:
                self._drop_blocked(gone)

    def _settle(self, results: list[int], done: int, deadline: int) -> None:
        with self._cond:
            self.late_ns_max = max(self.late_ns_max, done - deadline)
            for (key, item), n in zip(self._inflight, results, strict=True):
                line = self._lines[key]
                if not line.items or line.items[0] is not item:
                    continue  # discarded or finished while it was being written
                if n < 0 and n != -errno.EAGAIN:
                    line.items.popleft()  # the client is gone: these bytes reach nobody
                    line.pending -= len(item[1])
                    line.dropped += len(item[1])
                elif n < len(item[1]):
                    item[1] = item[1][max(n, 0):]
                    line.pending -= max(n, 0)
                    line.blocked = True
                else:
                    line.items.popleft()
                    line.pending -= n
                if n > 0 and self.on_written is not None:
                    self.on_written(key, item[1] if n >= len(item[1]) else item[1][:n], done)
                if line.items and not line.blocked:
                    self._push(line.items[0][0], key)
            self._inflight.clear()
            self._cond.notify_all()

    def _drop_blocked(self, fds: list[int]) -> None:
        with self._cond:
            for line in self._lines.values():
                if line.blocked and line.fd in fds:
                    line.dropped += line.pending
                    line.items.clear()
                    line.pending = 0
                    line.blocked = False

    def _unblock(self, fds: list[int]) -> None:
        with self._cond:
            for key, line in self._lines.items():
                if line.blocked and line.fd in fds:
                    line.blocked = False
                    if line.items:
                        self._push(line.items[0][0], key)


class PacedPort(Protocol):
    """A port that hands its writes to `emitter` while one is set (`pty.PtyPort`)."""

    emitter: Emitter | None


def pace(loop: EventLoop, ports: Iterable[PacedPort], lead_s: float = LEAD_S) -> Emitter:
    """Realtime modes: `ports` write through one started emitter, and `loop` runs `lead_s`
    ahead of the wall so that what they write is ready before its time."""
    if loop.mode == "lockstep":
        raise ValueError("lockstep has no wall time to keep: pace only realtime modes")
    emitter = Emitter(loop.wall_at).start()
    for port in ports:
        port.emitter = emitter
    loop.lead_s = lead_s
    emitter.loop_priority = pacewrite.prepare_thread(
        LOOP_PRIORITY, os.environ.get("HIL_LOOP_PRIORITY", "normal"))
    # A machine-wide setting, so only when asked (emulators/ptyworkers.py).
    emitter.pty_workers = ptyworkers.raise_workers(os.environ.get("HIL_PTY_WORKERS"))
    return emitter


def unpace(loop: EventLoop, ports: Iterable[PacedPort], emitter: Emitter) -> None:
    """Back to writing from the loop as it gets to each write (what waits goes out now), and
    the emitter's thread ended."""
    for port in ports:
        emitter.finish(port)
        port.emitter = None
    loop.lead_s = 0.0
    emitter.stop()


def _drain(fd: int) -> None:
    try:
        while os.read(fd, 4096):
            pass
    except OSError:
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

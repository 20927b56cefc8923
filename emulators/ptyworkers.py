"""The kernel's threads that carry a pty's bytes, raised for a real-time run when asked.

A write to a pty master does not wake the reader of the slave itself: the kernel queues the
delivery (the tty buffer's work item) on its unbound workqueue, whose worker threads
(`kworker/u*`) run at normal priority. With another process keeping a core busy, that worker
waits for a CPU like any normal thread, and a scan written on time reaches its reader up to a
few milliseconds late (docs/BENCHMARKS.md, the real-time section). The same holds for the
navigator's bytes coming back.

Raising those threads to SCHED_FIFO is a setting of the machine, not of one run: every unbound
work item then runs at that priority. So the harness does it only when asked
(`HIL_PTY_WORKERS=fifo`), only where permitted (root or CAP_SYS_NICE), and puts each thread back
as it found it when the run ends (also at interpreter exit, should the run not end cleanly; a
SIGKILL leaves them raised until the kernel retires them). A worker the kernel starts during the
run is raised within a second (a thread looks for new ones while the run lasts).

For a lockstep benchmark on one core, `unbound_work_on` confines the same work to that core:
left to the kernel, the worker runs on the other, idle core, and every delivery then costs two
wake-ups across cores (about 30 us of CPU each on a virtual machine, where a wake-up on the
same core costs 2), which the benchmark would count as the harness's and the navigator's.
"""

from __future__ import annotations

import atexit
import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

PROC = Path("/proc")
# Where the kernel's unbound workqueues may run (every unbound workqueue's, a machine setting).
UNBOUND_CPUMASK = Path("/sys/devices/virtual/workqueue/cpumask")
WATCH_S = 1.0  # how often a run looks for workers the kernel started since
PRIORITY = 2  # between the emitter's thread (3), which other unbound work (a file's writeback) must
# not delay, and the loop's and a client's (1), which must not delay a delivery
_PF_KTHREAD = 0x00200000  # task flag of a kernel thread (/proc/PID/stat field 9)


@dataclass(frozen=True)
class Worker:
    pid: int
    started: int  # clock ticks after boot (stat field 22): tells a reused pid apart
    policy: int
    priority: int


def _stat(pid: int) -> tuple[str, int, int] | None:
    """(comm, flags, start time) of a task, or None if it is gone."""
    try:
        raw = (PROC / str(pid) / "stat").read_text()
    except OSError:
        return None
    # The name sits in parentheses and may hold spaces; the fields after it are plain.
    comm = raw[raw.index("(") + 1:raw.rindex(")")]
    rest = raw[raw.rindex(")") + 2:].split()
    return comm, int(rest[6]), int(rest[19])


def unbound_workers() -> list[Worker]:
    """The kernel's unbound workqueue threads at normal priority (the high-priority pools'
    threads run at nice -20 and are left alone)."""
    found = []
    for entry in PROC.iterdir():
        if not entry.name.isdigit():
            continue
        pid = int(entry.name)
        st = _stat(pid)
        if st is None or not st[0].startswith("kworker/u") or not st[1] & _PF_KTHREAD:
            continue
        try:
            policy = os.sched_getscheduler(pid)
            if policy != os.SCHED_OTHER or os.getpriority(os.PRIO_PROCESS, pid) != 0:
                continue
            found.append(Worker(pid, st[2], policy, os.sched_getparam(pid).sched_priority))
        except OSError:
            continue  # gone meanwhile
    return found


@dataclass(eq=False)  # one run's record: found in `_outstanding` by identity, not by its fields
class Raised:
    """The workers raised for one run; `restore` puts them back (once)."""

    workers: list[Worker] = field(default_factory=list)
    refused: int = 0  # threads the machine did not let us raise
    _stop: threading.Event = field(default_factory=threading.Event)
    _watcher: threading.Thread | None = None

    def describe(self) -> str:
        if not self.workers:
            return "pty workers normal" + (" (not permitted)" if self.refused else "")
        return f"pty workers SCHED_FIFO {PRIORITY} ({len(self.workers)} raised)"

    def raise_normal(self) -> int:
        """Raise every unbound worker now at normal priority; how many were."""
        raised = 0
        for w in unbound_workers():
            try:
                os.sched_setscheduler(w.pid, os.SCHED_FIFO, os.sched_param(PRIORITY))
            except OSError:
                self.refused += 1
                continue
            with _lock:
                self.workers.append(w)
            raised += 1
        return raised

    def watch(self, interval_s: float | None = None) -> None:
        """Until `restore`, raise every `interval_s` (`WATCH_S`) the workers the kernel has
        started since (or that another run put back meanwhile)."""
        every = WATCH_S if interval_s is None else interval_s

        def look() -> None:
            while not self._stop.wait(every):
                self.raise_normal()
        self._watcher = threading.Thread(target=look, name="pty-workers", daemon=True)
        self._watcher.start()

    def restore(self) -> None:
        self._stop.set()
        if self._watcher is not None and self._watcher is not threading.current_thread():
            self._watcher.join()
        with _lock:
            workers, self.workers = self.workers, []
            if self in _outstanding:
                _outstanding.remove(self)
        for w in workers:
            st = _stat(w.pid)
            if st is None or st[2] != w.started:
                continue  # retired by the kernel; the pid may now be another task's
            try:
                os.sched_setscheduler(w.pid, w.policy, os.sched_param(w.priority))
            except OSError:
                pass


_lock = threading.Lock()
_outstanding: list[Raised] = []


def raise_workers(ask: str | None) -> Raised:
    """With `ask` "fifo", the unbound workers in SCHED_FIFO where permitted; otherwise nothing.
    The result's `restore` undoes it."""
    raised = Raised()
    if ask != "fifo" or not hasattr(os, "SCHED_FIFO"):
        return raised
    with _lock:
        _outstanding.append(raised)
    if raised.raise_normal():
        raised.watch()  # where none could be raised, later ones will not be either
    return raised


def cpumask(cpus: set[int]) -> str:
    """The kernel's text of a CPU mask: hexadecimal, in comma-separated groups of 32 bits."""
    bits = sum(1 << c for c in cpus)
    groups = []
    while True:
        groups.append(f"{bits & 0xFFFFFFFF:08x}")
        bits >>= 32
        if not bits:
            break
    return ",".join(reversed(groups)).lstrip("0") or "0"


_masks_to_restore: list[tuple[Path, str]] = []


@contextmanager
def unbound_work_on(cpus: set[int], path: Path = UNBOUND_CPUMASK) -> Iterator[bool]:
    """While the block runs, the kernel's unbound work on `cpus` only, where permitted (root);
    yields whether it is. The mask is put back as it was after the block, or at interpreter
    exit should the block not end."""
    try:
        before = path.read_text().strip()
        path.write_text(cpumask(cpus))
    except OSError:
        yield False
        return
    _masks_to_restore.append((path, before))
    try:
        yield True
    finally:
        _masks_to_restore.remove((path, before))
        path.write_text(before)


@atexit.register
def _restore_all() -> None:
    for raised in list(_outstanding):
        raised.restore()
    for path, mask in reversed(_masks_to_restore):
        try:
            path.write_text(mask)
        except OSError:
            pass

"""The kernel's pty workers raised for a real-time run (emulators/ptyworkers.py): only when asked,
each put back as it was, and never a task that merely reuses a raised worker's pid. Whether
raising them shortens a delivery is a benchmark (tools/bench_realtime.py, the `tuned` path)."""

from __future__ import annotations

import os
import time

import pytest

from emulators import ptyworkers
from emulators.emitter import pace, unpace
from emulators.loop import EventLoop

pytestmark = pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")


def policies(workers: list[ptyworkers.Worker]) -> dict[int, int]:
    """Each worker's scheduling class now (those still there)."""
    out = {}
    for w in workers:
        try:
            out[w.pid] = os.sched_getscheduler(w.pid)
        except OSError:
            pass
    return out


def raised_or_skip() -> ptyworkers.Raised:
    raised = ptyworkers.raise_workers("fifo")
    if not raised.workers:
        raised.restore()
        pytest.skip("no unbound kernel workers, or not permitted to raise them (needs root)")
    return raised


def test_the_unbound_workers_are_kernel_threads_at_normal_priority():
    workers = ptyworkers.unbound_workers()
    if not workers:
        pytest.skip("this kernel shows no unbound workers")
    for w in workers:
        assert (ptyworkers.PROC / str(w.pid) / "comm").read_text().startswith("kworker/u")
        assert w.policy == os.SCHED_OTHER and w.priority == 0


def test_nothing_is_raised_unless_asked():
    for ask in (None, "", "normal"):
        raised = ptyworkers.raise_workers(ask)
        assert raised.workers == [] and raised.describe() == "pty workers normal"


def test_raised_workers_run_in_fifo_until_restored():
    raised = raised_or_skip()
    workers = list(raised.workers)
    try:
        now = policies(workers)
        assert now and set(now.values()) == {os.SCHED_FIFO}
        assert all(os.sched_getparam(pid).sched_priority == ptyworkers.PRIORITY for pid in now)
        assert f"({len(workers)} raised)" in raised.describe()
        assert not {w.pid for w in ptyworkers.unbound_workers()} & set(now)  # no longer normal
    finally:
        raised.restore()
    assert set(policies(workers).values()) <= {os.SCHED_OTHER}
    raised.restore()  # a second time does nothing
    assert raised.workers == []


def test_a_worker_back_at_normal_priority_is_raised_again_while_the_run_lasts(monkeypatch):
    monkeypatch.setattr(ptyworkers, "WATCH_S", 0.02)
    raised = raised_or_skip()
    try:
        # As a worker the kernel started after the run began, or one another run put back.
        w = raised.workers[0]
        os.sched_setscheduler(w.pid, os.SCHED_OTHER, os.sched_param(0))
        deadline = time.monotonic() + 10.0
        while os.sched_getscheduler(w.pid) != os.SCHED_FIFO:
            assert time.monotonic() < deadline, "the watcher never raised it again"
            time.sleep(0.01)
    finally:
        raised.restore()
    assert os.sched_getscheduler(w.pid) == os.SCHED_OTHER
    assert raised._watcher is not None and not raised._watcher.is_alive()


def test_a_reused_pid_is_left_alone():
    me = ptyworkers._stat(os.getpid())
    assert me is not None
    # This process under a worker's record with another start time: as if the worker had been
    # retired and its pid handed to this process, which must keep its own scheduling.
    stranger = ptyworkers.Worker(os.getpid(), me[2] + 1, os.SCHED_FIFO, 5)
    ptyworkers.Raised(workers=[stranger]).restore()
    assert os.sched_getscheduler(0) == os.SCHED_OTHER


def test_a_paced_run_raises_them_when_asked_and_its_end_restores_them(monkeypatch):
    loop = EventLoop(mode="realtime")
    monkeypatch.setenv("HIL_PTY_WORKERS", "fifo")
    emitter = pace(loop, [])
    try:
        workers = list(emitter.pty_workers.workers)
        if not workers:
            pytest.skip("not permitted to raise the kernel's workers (needs root)")
        assert set(policies(workers).values()) == {os.SCHED_FIFO}
    finally:
        unpace(loop, [], emitter)
        loop.close()
    assert set(policies(workers).values()) <= {os.SCHED_OTHER}
    assert emitter.pty_workers.workers == []

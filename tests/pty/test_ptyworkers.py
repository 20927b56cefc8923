"""The kernel's pty workers raised for a real-time run (emulators/ptyworkers.py): only when asked,
each put back as it was, and never a task that merely reuses a raised worker's pid. Whether
raising them shortens a delivery is a benchmark (tools/bench_realtime.py, the `tuned` path).
The same work confined to a set of CPUs for a lockstep benchmark, the mask put back after
(tools/bench_lockstep.py); here on a file standing in for the kernel's, which a test must not
change."""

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


@pytest.mark.parametrize(("cpus", "text"), [({0}, "1"), ({0, 1}, "3"), ({4}, "10"),
                                            ({33}, "2,00000000"), ({0, 40}, "100,00000001")])
def test_a_cpu_mask_is_written_as_the_kernel_reads_it(cpus, text):
    assert ptyworkers.cpumask(cpus) == text


def test_unbound_work_is_confined_while_the_block_runs_and_put_back_after(tmp_path):
    mask = tmp_path / "cpumask"
    mask.write_text("3\n")
    with ptyworkers.unbound_work_on({0}, path=mask) as confined:
        assert confined
        assert mask.read_text() == "1"
    assert mask.read_text() == "3"
    with pytest.raises(RuntimeError), ptyworkers.unbound_work_on({1}, path=mask):
        assert mask.read_text() == "2"
        raise RuntimeError("a flight that fails")
    assert mask.read_text() == "3"


def test_where_the_mask_cannot_be_written_nothing_is_confined(tmp_path):
    with ptyworkers.unbound_work_on({0}, path=tmp_path / "missing" / "cpumask") as confined:
        assert not confined

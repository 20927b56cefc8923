"""Flights on every core: each run in its own process (and so its own ptys and temp dirs),
results handed back in the order they were asked for; a signal to the battery ends every
worker, every navigator and every device, and keeps what was recorded (`workers`)."""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing.connection import wait as mp_wait
from typing import Any

from harness import interrupt
from harness.process import die_with_parent
from harness.run import RunOptions, RunResult, run_scenario
from harness.scenario import Scenario
from harness.session import signals_held

# Wall seconds a worker gets, once told to stop, to end its flight and write its files.
WORKER_STOP_GRACE_S = 20.0


@dataclass
class Flight:
    """What a battery keeps of one run (a RunResult, less what does not cross processes)."""

    name: str
    passed: bool
    safety: str
    failures: list[tuple[str, str]]  # (criterion, detail)
    metrics: dict[str, Any]
    out: str
    end_reason: str
    wall_s: float
    sim_s: float
    extra: dict[str, Any] = field(default_factory=dict)


def summarize(res: RunResult) -> Flight:
    return Flight(res.scenario, res.passed, str(res.metrics.get("safety", "")),
                  [(x.criterion, x.detail) for x in res.verdict.failures()],
                  {k: v for k, v in res.metrics.items() if isinstance(v, int | float | str | bool | type(None))},
                  str(res.out), res.end_reason, res.wall_s, res.sim_s)


def fly(job: tuple[Scenario, RunOptions]) -> Flight:
    """One flight, in a battery's worker or in the battery's own process."""
    sc, opts = job
    with interrupt.flying():
        if interrupt.requested():
            raise KeyboardInterrupt  # queued before the battery stopped: never started
        return summarize(run_scenario(sc, opts))


def default_jobs() -> int:
    return os.cpu_count() or 1


def _worker_start(battery: int, own_group: bool) -> None:
    """First thing in each worker: it is told to stop (SIGTERM) when the battery's process dies,
    however that dies, and it takes signals as a worker (harness/interrupt.py); a worker in a
    group of its own (one that runs a build, say) ends with its whole group instead."""
    if own_group:
        os.setpgid(0, 0)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, _end_own_group)
    else:
        interrupt.install_worker(battery)
    die_with_parent(signal.SIGTERM, battery)


def _end_own_group(signum: int, frame: object) -> None:
    os.killpg(0, signal.SIGKILL)  # this worker and everything it started


@contextlib.contextmanager
def workers(n: int, method: str = "fork", own_group: bool = False) -> Iterator[ProcessPoolExecutor]:
    """A pool of `n` worker processes that ends with the battery: when anything (Ctrl-C, SIGTERM,
    an error) leaves the block, every flight not started is cancelled, each worker is told once
    to stop (SIGTERM: a flight ends at its next turn, its navigator ended, its links removed, its
    recording finalized) and waited for, WORKER_STOP_GRACE_S at most before SIGKILL (their
    navigators then die with them). `own_group` puts each worker in a process group of its own
    (for a worker whose children must end with it)."""
    before = set(mp.active_children())
    pool = ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context(method),
                               initializer=_worker_start, initargs=(os.getpid(), own_group))
    try:
        yield pool
    except BaseException:
        with signals_held():  # a second Ctrl-C waits until the workers are gone
            stop(pool, [p for p in mp.active_children() if p not in before])
        raise
    pool.shutdown(wait=True)


def stop(pool: ProcessPoolExecutor, procs: list[mp.process.BaseProcess]) -> None:
    """Cancel what has not started, SIGTERM each worker once, wait for them, SIGKILL the rest."""
    pool.shutdown(wait=False, cancel_futures=True)
    if procs:
        print(f"hil: stopping {len(procs)} worker(s): flights in the air end and keep their "
              "recordings", file=sys.stderr, flush=True)
    for p in procs:
        p.terminate()
    deadline = time.monotonic() + WORKER_STOP_GRACE_S
    alive = list(procs)
    while alive and time.monotonic() < deadline:
        # The sentinels, not join: the pool's own thread reaps its workers.
        mp_wait([p.sentinel for p in alive], max(0.0, deadline - time.monotonic()))
        alive = [p for p in alive if p.is_alive()]
    for p in alive:
        print(f"hil: worker {p.pid} did not end within {WORKER_STOP_GRACE_S:g} s: killed",
              file=sys.stderr, flush=True)
        p.kill()
    pool.shutdown(wait=True)


def fly_all(jobs: Sequence[tuple[Scenario, RunOptions]], n_workers: int,
            on_done: Callable[[int, Flight], None] | None = None) -> list[Flight]:
    """Fly every (scenario, options), `n_workers` at a time; the flights in the order given."""
    if n_workers <= 1:
        out = []
        for i, job in enumerate(jobs):
            out.append(fly(job))
            if on_done is not None:
                on_done(i, out[-1])
        return out
    results: list[Flight | None] = [None] * len(jobs)
    # fork: the harness is single-threaded, and a worker starts with the scenarios already read.
    with workers(n_workers) as pool:
        futures = {pool.submit(fly, job): i for i, job in enumerate(jobs)}
        for fut, i in futures.items():
            results[i] = fut.result()
            if on_done is not None:
                on_done(i, results[i])
    return [r for r in results if r is not None]

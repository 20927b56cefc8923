"""Flights on every core: each run in its own process (and so its own ptys and temp dirs),
results handed back in the order they were asked for."""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from harness.run import RunOptions, RunResult, run_scenario
from harness.scenario import Scenario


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


def _fly(job: tuple[Scenario, RunOptions]) -> Flight:
    sc, opts = job
    return summarize(run_scenario(sc, opts))


def default_jobs() -> int:
    return os.cpu_count() or 1


def fly_all(jobs: Sequence[tuple[Scenario, RunOptions]], workers: int,
            on_done: Callable[[int, Flight], None] | None = None) -> list[Flight]:
    """Fly every (scenario, options), `workers` at a time; the flights in the order given."""
    if workers <= 1:
        out = []
        for i, job in enumerate(jobs):
            out.append(_fly(job))
            if on_done is not None:
                on_done(i, out[-1])
        return out
    results: list[Flight | None] = [None] * len(jobs)
    # fork: the harness is single-threaded, and a worker starts with the scenarios already read.
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("fork")) as pool:
        futures = {pool.submit(_fly, job): i for i, job in enumerate(jobs)}
        for fut in futures:
            i = futures[fut]
            results[i] = fut.result()
            if on_done is not None:
                on_done(i, results[i])
    return [r for r in results if r is not None]

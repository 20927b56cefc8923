"""A scenario's faults fired at their simulated times, each applied to its targets and recorded
on `/faults` (with the keys as the scenario gave them)."""

from __future__ import annotations

import heapq
from collections.abc import Callable
from typing import Any

from harness.faults.catalogue import CATALOGUE, FaultTargets, validate

Record = Callable[[float, dict[str, Any]], None]


class FaultSchedule:
    """A device of the event loop that fires the scenario's faults at their simulated times."""

    def __init__(self, entries: tuple[dict[str, Any], ...], targets: FaultTargets, record: Record,
                 where: str) -> None:
        self.targets = targets
        self.record = record
        self.fired: list[dict[str, Any]] = []
        self._queue: list[tuple[float, int, str, dict[str, Any]]] = []
        for i, entry in enumerate(entries):
            kind, at, params = validate(entry, f"{where}: faults[{i}]")
            heapq.heappush(self._queue, (at, i, kind, params))

    def next_event_time(self) -> float | None:
        return self._queue[0][0] if self._queue else None

    def advance(self, now: float) -> None:
        while self._queue and self._queue[0][0] <= now + 1e-12:
            _at, i, kind, params = heapq.heappop(self._queue)
            CATALOGUE[kind].apply(params, self.targets, now)
            event = {"t": now, "index": i, "kind": kind, **params}
            self.fired.append(event)
            self.record(now, event)

    def selector_events(self) -> list[tuple[int, int]]:
        return []

    def on_ready(self, fd: int, events: int, now: float) -> None:
        pass

    def poll_connection(self, now: float) -> None:
        pass

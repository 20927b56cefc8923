"""A scenario's faults fired at their simulated times, each applied to its targets and recorded
on `/faults` (with the keys as the scenario gave them)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from emulators.timeline import Timeline, TimelineDevice
from harness.faults.catalogue import CATALOGUE, FaultTargets, validate

Record = Callable[[float, dict[str, Any]], None]
# A fault fires when the loop reaches its time (float slack of a time written in a scenario).
TOLERANCE_S = 1e-12


class FaultSchedule(TimelineDevice):
    """A device of the event loop that fires the scenario's faults at their simulated times, in
    time order and, at one instant, in the scenario's order."""

    def __init__(self, entries: tuple[dict[str, Any], ...], targets: FaultTargets, record: Record,
                 where: str) -> None:
        super().__init__(Timeline(TOLERANCE_S, stamp="now"))
        self.targets = targets
        self.record = record
        self.fired: list[dict[str, Any]] = []
        for i, entry in enumerate(entries):
            kind, at, params = validate(entry, f"{where}: faults[{i}]")
            self.timeline.at(at, lambda now, i=i, kind=kind, params=params: self._fire(i, kind, params, now),
                             label=kind)

    def _fire(self, index: int, kind: str, params: dict[str, Any], now: float) -> None:
        CATALOGUE[kind].apply(params, self.targets, now)
        event = {"t": now, "index": index, "kind": kind, **params}
        self.fired.append(event)
        self.record(now, event)

"""One scheduler of timed actions on simulated time, for everything that fires "at t, do this".

Actions fire in (time, insertion order): a heap of (t, sequence number), so two actions at the
same instant fire in the order they were scheduled. An action is due when its time is at most
`now + tolerance` (float slack: a time computed as a sum may land a hair after the instant the
loop reached). An action scheduled while others fire is fired in the same `run_due` if it is due.

`stamp` says which time an action is handed: "due", its own scheduled time (faults that must land
on their instant whatever the caller's clock reads), or "now", the time `run_due` was called with
(a loop device whose actions happen when the loop gets there).
"""

from __future__ import annotations

import heapq
from collections.abc import Callable
from typing import Literal

from emulators.loop import LoopDevice

Action = Callable[[float], None]
Stamp = Literal["due", "now"]


class Timeline:
    def __init__(self, tolerance: float = 1e-9, *, stamp: Stamp = "due") -> None:
        if stamp not in ("due", "now"):
            raise ValueError(f"stamp {stamp!r}: expected 'due' or 'now'")
        self.tolerance = tolerance
        self.stamp = stamp
        self._heap: list[tuple[float, int, str, Action]] = []
        self._seq = 0

    def at(self, t: float, fn: Action, label: str = "") -> None:
        """Schedule `fn(time)` at simulated time `t` (`label` names it in `pending()`)."""
        heapq.heappush(self._heap, (t, self._seq, label, fn))
        self._seq += 1

    def next_time(self) -> float | None:
        return self._heap[0][0] if self._heap else None

    def run_due(self, now: float) -> int:
        """Fire every action due by `now`, in order; returns how many fired."""
        fired = 0
        while self._heap and self._heap[0][0] <= now + self.tolerance:
            t, _, _, fn = heapq.heappop(self._heap)
            fn(t if self.stamp == "due" else now)
            fired += 1
        return fired

    def pending(self) -> list[tuple[float, str]]:
        """(time, label) of what is still to fire, in firing order."""
        return [(t, label) for t, _, label, _ in sorted(self._heap)]

    def __len__(self) -> int:
        return len(self._heap)


class TimelineDevice(LoopDevice):
    """A Timeline as a device of the event loop: its next action is the device's next event."""

    def __init__(self, timeline: Timeline) -> None:
        self.timeline = timeline

    def next_event_time(self) -> float | None:
        return self.timeline.next_time()

    def advance(self, now: float) -> None:
        self.timeline.run_due(now)

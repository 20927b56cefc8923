"""Lockstep's batch of instants (`EventLoop.batch_while_alone`): the events of a few devices (the
plant's fixed steps, the autopilot's streams, the truth sampler) run one instant after another
in one loop iteration while only they are due and nothing outside the loop would act on the
instants in between.

Each instant is dispatched exactly as an iteration of its own would be. Where one member alone
is due over a stretch of instants and can take them in one call (a `Runner`: the plant's steps
computed ahead), it does: its events strictly before the next event of any other device, and
before the instant up to which `unobserved()` is known to stay true (`horizon()`). That is the
same sequence of events, in the same order, without a pass over every device at each of them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol


class Timed(Protocol):
    """What the batch asks of every device (a `loop.Device`)."""

    def next_event_time(self) -> float | None: ...


class Clock(Protocol):
    now: float


class Stats(Protocol):
    events: int


class Loop(Protocol):
    """What the batch needs of the loop (`loop.EventLoop`)."""

    clock: Clock
    stats: Stats

    @property
    def holding(self) -> bool: ...

    @property
    def devices_version(self) -> int: ...

    def dispatch(self, devices: Sequence[Timed]) -> None: ...


class Runner(Protocol):
    """A member that can take a stretch of its own events in one call."""

    def run_before(self, limit: float) -> tuple[int, float]:
        """Take its next events due strictly before `limit` while it can do so without anyone
        else acting; (how many it took, the time of the last), (0, nan) for none."""
        ...


@dataclass(frozen=True)
class InstantBatch:
    members: frozenset[int]
    unobserved: Callable[[], bool]
    steady: frozenset[int]
    ahead: Callable[[float | None], None] | None
    runner: Runner | None = None
    # Simulated time before which `unobserved()` stays what it is while only members act.
    horizon: Callable[[], float] | None = None

    def run(self, loop: Loop, devices: Sequence[Timed]) -> None:
        """The batch's instants from the loop's current time on, until one is not the batch's."""
        # The steady devices' earliest event, asked once; the rest (in the loop's order) at
        # every instant. An instant the batch runs is before every steady event, so those
        # devices have nothing due in it and its dispatch can pass them by.
        t_steady = None
        live, flagged, version = [], [], loop.devices_version
        members = self.members
        for d in devices:
            if id(d) not in self.steady:
                live.append(d)
                flagged.append((d, id(d) in members))
            elif (u := d.next_event_time()) is not None and (t_steady is None or u < t_steady):
                t_steady = u
        ahead, runner = self.ahead, self.runner
        planned = ahead is None
        # True after the runner's planned steps: `unobserved()` was true before them and stays
        # so up to `horizon()`, which bounded them (no crash, no landing, no byte read).
        still = False
        try:
            while not loop.holding and (still or self.unobserved()) and loop.devices_version == version:
                still = False
                t_member, t_other, first, t_next = None, t_steady, None, math.inf
                for d, mine in flagged:
                    u = d.next_event_time()
                    if u is None:
                        continue
                    if mine:
                        if t_member is None or u < t_member:
                            if t_member is not None:
                                t_next = t_member
                            t_member, first = u, d
                        elif u < t_next:
                            t_next = u
                    elif t_other is None or u < t_other:
                        t_other = u
                if t_member is None or (t_other is not None and t_other <= t_member):
                    return  # nothing of ours is due, or someone else is: an iteration of its own
                if not planned:  # once, as the first instant runs: up to the first other event
                    ahead(math.inf if t_other is None else t_other)  # type: ignore[misc]
                    planned = True
                if first is runner and self.horizon is not None:
                    limit = min(t_next, math.inf if t_other is None else t_other, self.horizon())
                    taken, last = runner.run_before(limit)  # type: ignore[union-attr]
                    if taken:
                        loop.clock.now = max(loop.clock.now, last)
                        loop.stats.events += taken
                        still = True
                        continue
                loop.clock.now = max(loop.clock.now, t_member)
                loop.dispatch(live)
        finally:
            if ahead is not None:
                ahead(None)

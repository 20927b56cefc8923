"""Impairments the fault catalogue switches on and off: what a scanner sees (extra range noise,
beam dropouts, things that are not in the floor plan: a person walking through, a wall off the
alpha grid) and what the MAVLink link carries (lost, corrupted or late messages).

Both wrap the real thing and stay transparent while nothing is active, so a run without faults
is unchanged by them. Randomness comes from the run's seed.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from harness.raycast import WEAK, ScannerView, cast_rays
from harness.world.model import Material, Pillar, Wall, World


@dataclass
class Obstacle:
    """Something in the room for a while: a wall segment, or a person walking a straight line."""

    t0: float
    t1: float
    make: Callable[[float], World]


def person(t0: float, p0: tuple[float, float], p1: tuple[float, float], speed: float,
           floor: float, radius: float = 0.25, height: float = 1.8) -> Obstacle:
    length = math.dist(p0, p1)
    dur = length / max(speed, 1e-3)

    def at(t: float) -> World:
        f = min(max((t - t0) / dur, 0.0), 1.0)
        c = (p0[0] + f * (p1[0] - p0[0]), p0[1] + f * (p1[1] - p0[1]))
        return World("person", pillars=(Pillar("person", c, radius, floor, floor + height),), floor_m=-1e9, ceiling_m=1e9)

    return Obstacle(t0, t0 + dur, at)


def wall(t0: float, t1: float, p0: tuple[float, float], p1: tuple[float, float], floor: float,
         ceiling: float) -> Obstacle:
    w = World("outlier", walls=(Wall("outlier", p0, p1, floor, ceiling, Material.MATTE),), floor_m=-1e9, ceiling_m=1e9)
    return Obstacle(t0, t1, lambda t: w)


class ImpairedView:
    """A scanner's range source with optional extra noise, dropouts and temporary obstacles."""

    def __init__(self, view: ScannerView, rng: np.random.Generator) -> None:
        self.view = view
        self.rng = rng
        self.noise: tuple[float, float, float] | None = None  # (sigma_m, t0, t1)
        self.dropout: tuple[float, float, float] | None = None  # (probability, t0, t1)
        self.obstacles: list[Obstacle] = []

    def cast(self, times: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r, weak = self.view.cast(times, angles)
        t = float(np.mean(times)) if len(times) else 0.0
        live = [o for o in self.obstacles if o.t0 <= t <= o.t1]
        if live:
            r, weak = np.array(r, dtype=float), np.array(weak, dtype=bool)
            origins, dirs = self.view.rays(times, angles)
            for o in live:
                hits = cast_rays(o.make(t), origins, dirs)
                nearer = hits.range_m < r
                r = np.where(nearer, hits.range_m, r)
                weak = np.where(nearer, hits.klass == WEAK, weak)
        if self.noise is not None and self.noise[1] <= t <= self.noise[2]:
            r = np.where(np.isfinite(r), r + self.rng.normal(0.0, self.noise[0], np.shape(r)), r)
        if self.dropout is not None and self.dropout[1] <= t <= self.dropout[2]:
            r = np.where(self.rng.random(np.shape(r)) < self.dropout[0], np.inf, r)
        return r, weak


class LinkImpairment:
    """Lost, corrupted and late MAVLink messages on the companion link, both ways.

    The stub writes one message per `send`, and the navigator's bytes arrive in the chunks the
    pty delivers, so loss and corruption act on whole messages going out and on chunks coming in.
    Latency holds the autopilot's messages back on simulated time (an event of the loop) and keeps
    their order. Only the way to the navigator is delayed: in lockstep the harness waits for the
    navigator's answer to each scan, which a delay on the way back would hold forever.
    """

    def __init__(self, link: object, rng: np.random.Generator) -> None:
        self.link = link
        self.rng = rng
        self.loss = 0.0
        self.corrupt = 0.0
        self.latency_s = 0.0
        self.until = -math.inf
        self.both_ways = False  # loss and corruption also on what the navigator sends
        self.lost = 0
        self.corrupted = 0
        self._queue: list[tuple[float, int, str, bytes]] = []
        self._seq = 0
        self._last_due = -math.inf
        self._send = link.send  # type: ignore[attr-defined]
        link.send = self._out  # type: ignore[attr-defined]
        self._rx: Callable[[bytes, float], None] | None = None

    def wrap_rx(self) -> None:
        """Call after the stub has attached its receiver to the link."""
        self._rx = self.link.on_bytes  # type: ignore[attr-defined]
        self.link.on_bytes = self._in  # type: ignore[attr-defined]

    def _active(self, now: float) -> bool:
        return now < self.until

    def _spoil(self, data: bytes) -> bytes | None:
        if self.loss and self.rng.random() < self.loss:
            self.lost += 1
            return None
        if self.corrupt and self.rng.random() < self.corrupt and data:
            b = bytearray(data)
            i = int(self.rng.integers(0, len(b)))
            b[i] ^= 1 << int(self.rng.integers(0, 8))
            self.corrupted += 1
            return bytes(b)
        return data

    def _pass(self, way: str, data: bytes, now: float) -> None:
        if way == "out":
            self._send(data, now)
        elif self._rx is not None:
            self._rx(data, now)

    def _route(self, way: str, data: bytes, now: float) -> None:
        active = self._active(now) and (way == "out" or self.both_ways)
        spoiled = self._spoil(data) if active else data
        if spoiled is None:
            return
        if way == "in":
            self._pass(way, spoiled, now)
            return
        delay = self.latency_s if self._active(now) else 0.0
        if delay <= 0 and not self._queue:
            self._pass(way, spoiled, now)
            return
        # Late bytes keep their order: none overtakes what is already waiting.
        due = max(now + delay, self._last_due)
        self._last_due = due
        heapq.heappush(self._queue, (due, self._seq, way, spoiled))
        self._seq += 1

    def _out(self, data: bytes, now: float) -> None:
        self._route("out", data, now)

    def _in(self, data: bytes, now: float) -> None:
        self._route("in", data, now)

    # Device protocol: the queue of late bytes is an event source on the loop.
    def next_event_time(self) -> float | None:
        return self._queue[0][0] if self._queue else None

    def advance(self, now: float) -> None:
        while self._queue and self._queue[0][0] <= now + 1e-12:
            _, _, way, data = heapq.heappop(self._queue)
            self._pass(way, data, now)

    def selector_events(self) -> list[tuple[int, int]]:
        return []

    def on_ready(self, fd: int, events: int, now: float) -> None:
        pass

    def poll_connection(self, now: float) -> None:
        pass

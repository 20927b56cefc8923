"""Impairments the fault catalogue switches on and off in what a scanner sees: extra range noise,
beam dropouts, things that are not in the floor plan (a person walking through, a wall off the
alpha grid). What the MAVLink link carries (lost, corrupted or late messages) is the stub's
`companion_filter`, `emulators.pixhawk.impairment.LinkImpairment`.

They wrap the real thing and stay transparent while nothing is active, so a run without faults
is unchanged by them. Randomness comes from the run's seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from emulators.scip.scan import Sweep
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

    def _switched_on(self) -> bool:
        return bool(self.obstacles) or self.noise is not None or self.dropout is not None

    def _acting(self, t: float) -> tuple[list[Obstacle], float | None, float | None]:
        """What acts on a scan at time `t`: the obstacles present, the extra noise's sigma and
        the dropouts' probability while they are on (None while off)."""
        live = [o for o in self.obstacles if o.t0 <= t <= o.t1]
        noise, dropout = self.noise, self.dropout
        sigma = noise[0] if noise is not None and noise[1] <= t <= noise[2] else None
        drop = dropout[0] if dropout is not None and dropout[1] <= t <= dropout[2] else None
        return live, sigma, drop

    def cast(self, times: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r, weak = self.view.cast(times, angles)
        if not self._switched_on():
            return r, weak  # no impairment switched on: nothing needs the scan's time
        t = float(np.mean(times)) if len(times) else 0.0
        live, sigma, drop = self._acting(t)
        if live:
            r, weak = np.array(r, dtype=float), np.array(weak, dtype=bool)
            origins, dirs = self.view.rays(times, angles)
            for o in live:
                hits = cast_rays(o.make(t), origins, dirs)
                nearer = hits.range_m < r
                r = np.where(nearer, hits.range_m, r)
                weak = np.where(nearer, hits.klass == WEAK, weak)
        if sigma is not None:
            r = np.where(np.isfinite(r), r + self.rng.normal(0.0, sigma, np.shape(r)), r)
        if drop is not None:
            r = np.where(self.rng.random(np.shape(r)) < drop, np.inf, r)
        return r, weak

    def cast_revolution(self, sweep: Sweep, t0: float, normal: np.ndarray, dist: np.ndarray,
                        inten: np.ndarray) -> bool:
        """The view's whole revolution in one call (`ScannerView.cast_revolution`) while nothing
        acts on the scan (what `cast` then returns is the view's own); False otherwise."""
        if self._switched_on():
            live, sigma, drop = self._acting(float(np.mean(t0 + sweep.offsets)))
            if live or sigma is not None or drop is not None:
                return False
        return self.view.cast_revolution(sweep, t0, normal, dist, inten)

"""The severity sweep: each fault kind flown at graded physical sizes, at both scan rates, in a
corridor and in an open room, each flight judged for safety. Per kind it says the largest size
survived, the sizes that failed safe and the sizes that failed unsafely.

The fault lands while the vehicle cruises at 1 m/s (`fixtures/scenarios/sweep/`). To sweep
another kind: a row in `SWEEPS` (the key that is its size, the sizes, any fixed keys).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.faults import CATALOGUE, FaultError
from harness.fixtures import REPO, find_scenario
from harness.pool import Flight, fly_all
from harness.run import RunOptions
from harness.safety import FAILED_SAFE, SURVIVED, UNSAFE
from harness.scenario import Device, Scenario

BASES = {"corridor": REPO / "fixtures" / "scenarios" / "sweep" / "corridor.toml",
         "room": REPO / "fixtures" / "scenarios" / "sweep" / "room.toml"}
FAULT_AT_S = 8.0  # cruising, in both bases
RATES_HZ = {40: 0, 10: 3}  # scan rate -> MD skip count of the UTM-30LX


@dataclass(frozen=True)
class Sweep:
    key: str  # the key that is the fault's size
    unit: str
    full: tuple[Any, ...]
    quick: tuple[Any, ...]
    fixed: tuple[tuple[str, Any], ...] = ()

    def entry(self, kind: str, size: Any) -> dict[str, Any]:
        return {"kind": kind, "at_s": FAULT_AT_S, **dict(self.fixed), self.key: size}


SWEEPS: dict[str, Sweep] = {
    "drop_frames": Sweep("duration_s", "s", (0.1, 0.3, 0.6, 1.2, 2.0, 5.0), (0.3, 2.0)),
    "stall": Sweep("duration_s", "s", (0.1, 0.3, 0.6, 1.2, 2.0, 5.0), (0.6,)),
    "disconnect": Sweep("duration_s", "s", (0.3, 1.0, 2.0, 5.0), (1.0,)),
    "range_noise": Sweep("sigma_m", "m", (0.01, 0.03, 0.1, 0.3), (0.03,), (("duration_s", 5.0),)),
    "beam_dropout": Sweep("probability", "", (0.1, 0.3, 0.6, 0.9), (0.3,), (("duration_s", 5.0),)),
    "mavlink_loss": Sweep("duration_s", "s", (0.3, 1.0, 2.0, 5.0), (1.0,), (("probability", 1.0),)),
    "mavlink_latency": Sweep("latency_s", "s", (0.02, 0.05, 0.1, 0.3), (0.05,), (("duration_s", 5.0),)),
    "wind": Sweep("velocity", "m/s", ([0.2, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]), ([0.5, 0.0, 0.0],)),
    # 0.3, 0.6, 1 and 2 m/s at the vehicle's 1.5 kg.
    "shove": Sweep("impulse_ns", "N s", ([0.45, 0.0, 0.0], [0.9, 0.0, 0.0], [1.5, 0.0, 0.0],
                                         [3.0, 0.0, 0.0]), ([0.9, 0.0, 0.0],)),
    "force_yaw": Sweep("delta_deg", "deg", (5.0, 15.0, 30.0, 44.0), (15.0,)),
}
DEPTHS = ("quick", "full")


@dataclass
class Point:
    kind: str
    size: Any
    base: str
    rate_hz: int
    flight: Flight

    @property
    def outcome(self) -> str:
        return self.flight.safety if self.flight.safety else (SURVIVED if self.flight.passed else UNSAFE)


def sweep_scenario(base: Scenario, kind: str, size: Any, rate_hz: int) -> Scenario:
    sw = SWEEPS[kind]
    skip = RATES_HZ[rate_hz]
    lidar_h = Device(base.devices.lidar_h.model, skip)
    name = f"{base.name}-{kind}-{_size_text(size)}-{rate_hz}hz"
    return dataclasses.replace(base, name=name, faults=(sw.entry(kind, size),),
                               devices=dataclasses.replace(base.devices, lidar_h=lidar_h))


def plan(kinds: list[str], depth: str, bases: list[str] | None = None,
         rates: list[int] | None = None) -> list[tuple[str, Any, str, int, Scenario]]:
    for k in kinds:
        if k not in SWEEPS:
            known = ", ".join(SWEEPS)
            raise FaultError(f"no severity sweep for fault kind {k!r}"
                             + ("" if k in CATALOGUE else " (not a fault kind)") + f"; expected one of {known}")
    if depth not in DEPTHS:
        raise FaultError(f"depth {depth!r}: expected one of {', '.join(DEPTHS)}")
    bases = bases or (list(BASES) if depth == "full" else ["corridor"])
    rates = rates or (list(RATES_HZ) if depth == "full" else [10, 40])
    loaded = {b: find_scenario(BASES[b]) for b in bases}
    out = []
    for k in kinds:
        sizes = SWEEPS[k].full if depth == "full" else SWEEPS[k].quick
        for size in sizes:
            for b in bases:
                for r in rates:
                    out.append((k, size, b, r, sweep_scenario(loaded[b], k, size, r)))
    return out


def run_sweep(kinds: list[str], depth: str, nav: str | None, out: Path, workers: int,
              bases: list[str] | None = None, rates: list[int] | None = None) -> list[Point]:
    todo = plan(kinds, depth, bases, rates)
    jobs = [(sc, RunOptions(nav=nav, out=out / sc.name, quiet=True, golden=False))
            for _k, _s, _b, _r, sc in todo]
    flights = fly_all(jobs, workers)
    return [Point(k, s, b, r, f) for (k, s, b, r, _sc), f in zip(todo, flights, strict=True)]


def _size_text(size: Any) -> str:
    if isinstance(size, list):
        return "x".join(f"{v:g}" for v in size)
    return f"{size:g}" if isinstance(size, int | float) else str(size)


def summary_rows(points: list[Point]) -> list[tuple[str, ...]]:
    """Per kind: the size key, the largest size survived everywhere, the sizes that failed safe
    somewhere, the sizes that failed unsafely somewhere (and where)."""
    rows = []
    for kind in dict.fromkeys(p.kind for p in points):
        pts = [p for p in points if p.kind == kind]
        sw = SWEEPS[kind]
        sizes = list(dict.fromkeys(_size_text(p.size) for p in pts))
        by = {s: [p for p in pts if _size_text(p.size) == s] for s in sizes}
        survived = [s for s in sizes if all(p.outcome == SURVIVED for p in by[s])]
        safe = [s for s in sizes if any(p.outcome == FAILED_SAFE for p in by[s])]
        unsafe = [s for s in sizes if any(p.outcome == UNSAFE for p in by[s])]
        where = sorted({f"{p.base}@{p.rate_hz}Hz" for p in pts if p.outcome == UNSAFE})
        rows.append((kind, f"{sw.key} ({sw.unit})" if sw.unit else sw.key,
                     survived[-1] if survived else "none", ", ".join(safe) or "-",
                     (", ".join(unsafe) + f" [{', '.join(where)}]") if unsafe else "-"))
    return rows


def point_rows(points: list[Point]) -> list[tuple[str, ...]]:
    return [(p.kind, _size_text(p.size), p.base, f"{p.rate_hz}", p.outcome,
             "; ".join(c for c, _ in p.flight.failures) or "-", f"{p.flight.wall_s:.1f}")
            for p in points]

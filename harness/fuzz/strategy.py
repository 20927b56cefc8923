"""The hypothesis strategy for generated flights: a building (`rooms.layout`), a mission
through it, a scan rate, a seed and at times one fault.

Everything is drawn as whole numbers with the simplest value first, so hypothesis's shrinking
means something: fewer rooms, no strip, no furniture, fewer waypoints, no turn, 0.8 m/s, no
fault or the smallest one, seed 0.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from typing import Any

from hypothesis import strategies as st
from hypothesis.internal.conjecture import providers

from harness.fuzz.draw import CLEARANCE_M, CRUISE_TOP_CM, Draw
from harness.fuzz.rooms import DoorSpec, Item, RoomSpec, Table, layout
from harness.scenario import Mission, Start, Waypoint

ALPHAS = (90, 45)


@contextlib.contextmanager
def seeded_draws() -> Iterator[None]:
    """While it holds, a seed draws the same flights whatever modules this process has loaded.

    Hypothesis mixes into its draws constants it reads from every local module loaded
    (`providers._get_local_constants`), so a flight run in this process (which imports the
    plotting modules), or a test file imported before, would change what a seed draws, and a
    second pass over the seed would no longer meet the flights the batch flew. Here it is given
    none (an internal of hypothesis: tests/test_fuzz_strategy.py checks the effect)."""
    saved = providers._get_local_constants
    providers._get_local_constants = providers.Constants  # type: ignore[assignment]
    providers.CONSTANTS_CACHE.cache.clear()
    try:
        yield
    finally:
        providers._get_local_constants = saved
        providers.CONSTANTS_CACHE.cache.clear()
FINISHES = ("plain", "dark", "window", "glass")
# (kind, the key that is its size, smallest, largest, scale, fixed keys): a size is drawn as a
# whole number between smallest and largest and divided by scale.
FAULTS: tuple[tuple[str, str, int, int, float, dict[str, Any]], ...] = (
    ("drop_frames", "duration_s", 10, 200, 100.0, {}),
    ("range_noise", "sigma_m", 5, 30, 1000.0, {"duration_s": 5.0}),
    ("mavlink_loss", "duration_s", 20, 100, 100.0, {"probability": 1.0}),
    ("force_yaw", "delta_deg", 5, 40, 1.0, {}),
)
# A yaw jump of alpha/2 or more looks the same in the scans as one the other way (docs/METHOD.md 5.4):
# the drawn jump stays this far under it.
YAW_JUMP_MARGIN_DEG = 5


def _item(alpha: int) -> st.SearchStrategy[Item]:
    kinds = ["shelf", "cabinet", "pillar", "screen"] + (["diagonal"] if alpha == 45 else [])
    return st.builds(
        _make_item, st.sampled_from(kinds), st.integers(0, 150), st.integers(30, 200),
        st.integers(80, 220), st.sampled_from(["matte", "dark", "glass"]),
        st.sampled_from([15, 20, 25, 30, 35, 55, 60, 65, 70, 75]))


def _make_item(kind: str, gap: int, length: int, top: int, material: str, angle: int) -> Item:
    if kind in ("shelf", "cabinet", "pillar") and material == "glass":
        material = "matte"  # glass only for screens: a glass shelf is not a thing to fly by
    if kind == "cabinet":
        top = min(top, 120)
    if kind == "diagonal":
        angle = 45
    return Item(kind, gap, length, top, material, angle if kind in ("screen", "diagonal") else 0)


def _fan() -> st.SearchStrategy[tuple[int, int, int]]:
    return st.integers(0, 100).flatmap(
        lambda u: st.tuples(st.integers(0, 7), st.just(u), st.integers(0, 100 - u)))


@st.composite
def _room(draw: st.DrawFn, alpha: int, table_top: int) -> RoomSpec:
    strip = st.one_of(st.just(0), st.integers(30, 80))
    s, n = draw(strip), draw(strip)
    tables = st.builds(Table, st.integers(0, 100), st.integers(0, 100), st.integers(80, 180),
                       st.integers(60, 90), st.integers(45, table_top), st.booleans())
    return RoomSpec(
        length=draw(st.integers(150, 600)), free_y=draw(st.integers(20, 450)),
        strip_s=s, strip_n=n,
        finish_s=draw(st.sampled_from(FINISHES)), finish_n=draw(st.sampled_from(FINISHES)),
        items_s=tuple(draw(st.lists(_item(alpha), max_size=3))) if s else (),
        items_n=tuple(draw(st.lists(_item(alpha), max_size=3))) if n else (),
        tables=tuple(draw(st.lists(tables, max_size=2))),
        interior=tuple(draw(st.lists(_fan(), max_size=2))))


def _fault(t_cruise_s: float, alpha: int) -> st.SearchStrategy[tuple[tuple[str, Any], ...]]:
    @st.composite
    def one(draw: st.DrawFn) -> tuple[tuple[str, Any], ...]:
        kind, key, lo, hi, scale, fixed = draw(st.sampled_from(FAULTS))
        if kind == "force_yaw":
            hi = min(hi, alpha // 2 - YAW_JUMP_MARGIN_DEG)
        size = draw(st.integers(lo, hi)) / scale
        # While cruising: after the take-off, before the mission's end.
        at = 6.0 + draw(st.integers(0, 70)) / 100.0 * max(t_cruise_s - 6.0, 0.0)
        return (("kind", kind), ("at_s", round(at, 2)), *sorted(fixed.items()), (key, size))

    return st.one_of(st.just(()), one())


@st.composite
def flights(draw: st.DrawFn, clearance_m: float = CLEARANCE_M, faults: bool = True) -> Draw:
    """One generated flight; its mission keeps `clearance_m` in plan from everything that
    reaches its flight band (see harness/fuzz/clearance.py)."""
    c = round(clearance_m * 100)
    alpha = draw(st.sampled_from(ALPHAS))
    cruise_lo = draw(st.integers(90, 120))
    n_rooms = draw(st.integers(1, 3))
    specs = [draw(_room(alpha, cruise_lo - 35)) for _ in range(n_rooms)]
    doors = [draw(st.builds(DoorSpec, st.integers(0, 100), st.integers(0, 100),
                            st.integers(0, 100), st.integers(200, 220))) for _ in range(n_rooms - 1)]
    chamfers = {}
    if alpha == 45:
        for corner in ("sw", "nw", "se", "ne"):
            chamfers[corner] = draw(st.one_of(st.just(0), st.integers(30, 100)))
    ceiling = draw(st.integers(260, 350))
    b = layout(specs, doors, chamfers, c, ceiling, draw(_fan()), draw(_fan()))
    turn = draw(st.sampled_from(range(360 // alpha)))
    yaw_b = math.radians(turn * alpha)
    world = b.world("generated", yaw_b)
    cs, sn = math.cos(yaw_b), math.sin(yaw_b)

    def place(p: tuple[float, float]) -> tuple[float, float]:
        x, y = p[0] / 100.0, p[1] / 100.0
        return (cs * x - sn * y, sn * x + cs * y)

    start_yaw = turn * alpha + draw(st.integers(-15, 15))
    speed = draw(st.one_of(st.just(80), st.integers(40, 100))) / 100.0  # the fixtures' 0.8 first
    yaw = float(start_yaw)
    wps = []
    for k, p in enumerate(b.waypoints):
        x, y = place(p)
        z = draw(st.integers(cruise_lo, CRUISE_TOP_CM)) / 100.0
        turn_by = draw(st.one_of(st.just(0), st.integers(-135, 135)))
        yaw = float((yaw + turn_by + 180) % 360 - 180)
        last = k == len(b.waypoints) - 1
        wps.append(Waypoint(x, y, z, yaw, speed, 1.0 if last else 0.0))
    sx, sy = place(b.start)
    mission = Mission(tuple(wps), takeoff_height_m=cruise_lo / 100.0)
    start = Start(sx, sy, float(start_yaw))
    skip = draw(st.sampled_from([3, 0]))  # 10 Hz, 40 Hz
    seed = draw(st.integers(0, 2**31 - 1))
    t_cruise = mission.path_length_m(start) / speed
    fault = draw(_fault(6.0 + t_cruise, alpha)) if faults else ()
    return Draw(world, start, mission, float(alpha), skip, seed, fault, len(b.rooms), c / 100.0)

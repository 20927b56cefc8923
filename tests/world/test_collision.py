"""The vehicle as a vertical cylinder against walls, boxes, pillars, floor and ceiling."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from harness.world import Box, Pillar, Wall, World, clearance
from harness.world.collision import collision


def test_free_and_walls(room: World) -> None:
    assert collision(room, (5, 3, 1), 0.3, 0.25) is None
    hit = collision(room, (9.8, 3, 1), 0.3, 0.25)
    assert hit is not None and hit.kind == "wall" and hit.id == "east"
    assert abs(hit.penetration_m - 0.1) < 1e-9


def test_floor_contact_is_not_a_collision(room: World) -> None:
    assert collision(room, (5, 3, 0.0), 0.3, 0.25) is None  # landed
    hit = collision(room, (5, 3, -0.1), 0.3, 0.25)
    assert hit is not None and hit.kind == "floor"


def test_ceiling(room: World) -> None:
    hit = collision(room, (5, 3, 2.9), 0.3, 0.25)
    assert hit is not None and hit.kind == "ceiling" and hit.id == "ceiling"


def test_box_below_is_free_and_beside_is_hit(room: World) -> None:
    w = replace(room, boxes=(Box("table", (5, 3), (1.6, 0.8), 0.0, 0.72, 0.76),))
    assert collision(w, (5, 3, 0.9), 0.3, 0.25) is None  # above the table
    hit = collision(w, (5, 3, 0.6), 0.3, 0.25)  # reaches into the top
    assert hit is not None and hit.kind == "box" and hit.id == "table"
    assert collision(w, (5, 3.6, 0.6), 0.3, 0.25) is not None  # 0.2 m beside the edge
    assert collision(w, (5, 3.8, 0.6), 0.3, 0.25) is None  # 0.4 m beside it


def test_pillar_and_gap_over_wall(room: World) -> None:
    w = replace(room, pillars=(Pillar("col", (2, 2), 0.25, 0, 3),),
                walls=(*room.walls, Wall("sill", (4, 0), (4, 6), 0.0, 0.9)))
    hit = collision(w, (2.4, 2, 1), 0.2, 0.25)
    assert hit is not None and hit.kind == "pillar" and hit.id == "col"
    assert collision(w, (4, 3, 1.0), 0.3, 0.25) is None  # over the sill
    assert collision(w, (4, 3, 0.8), 0.3, 0.25).id == "sill"


def test_clearance(room: World) -> None:
    d, what = clearance(room, 5, 1, 0.0, 1.0)
    assert abs(d - 1.0) < 1e-9 and what == "south"


def test_broadphase_skips_only_where_nothing_is_within_reach(monkeypatch) -> None:
    """The plan grid that lets collision() skip the exact test gives the exact test's answer
    everywhere: near and far from walls, boxes (rotated) and pillars, below and above."""
    import numpy as np

    from harness.world import collision as module
    from harness.world.floorplan import load_world

    world = load_world(Path(__file__).resolve().parents[2] / "fixtures" / "worlds" / "clutter.toml")
    world = replace(world, boxes=(*world.boxes, Box("tilted", (3.0, 3.0), (1.0, 0.4), 0.0, 1.0, 0.6)),
                    pillars=(*world.pillars, Pillar("post", (7.0, 2.0), 0.15, 0.0, 2.5)))
    x0, y0, x1, y1 = world.bounds()
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(x0 - 1, x1 + 1, 4000), rng.uniform(y0 - 1, y1 + 1, 4000),
                           rng.uniform(world.floor_m - 0.1, world.ceiling_m, 4000)])
    fast = [collision(world, p, 0.3, 0.25) for p in pts]

    class Everywhere:
        def near(self, x: float, y: float) -> bool:
            return True

    monkeypatch.setattr(module, "_grid", lambda w, r: Everywhere())
    exact = [collision(world, p, 0.3, 0.25) for p in pts]
    assert fast == exact
    assert sum(h is not None for h in exact) > 100  # the sample does touch things

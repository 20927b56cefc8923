"""Small hand-made worlds shared by the world tests."""

from __future__ import annotations

import pytest

from harness.world import Wall, World


def box_room(x1: float = 10.0, y1: float = 6.0, ceiling: float = 3.0, **kw: object) -> World:
    """A 10 m x 6 m room with its south-west corner at the origin."""
    walls = (Wall("south", (0, 0), (x1, 0), 0, ceiling), Wall("east", (x1, 0), (x1, y1), 0, ceiling),
             Wall("north", (x1, y1), (0, y1), 0, ceiling), Wall("west", (0, y1), (0, 0), 0, ceiling))
    return World("box_room", walls=walls, ceiling_m=ceiling, **kw)


@pytest.fixture
def room() -> World:
    return box_room()


@pytest.fixture
def make_room():
    """The `box_room` factory, for tests that need another size."""
    return box_room

"""The floor-plan format: what it builds, and errors that name the file and the key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from harness.world import Material, WorldError, load_world

GOOD = """
name = "t"
ceiling_m = 2.5
[[wall]]
name = "room"
points = [[0, 0], [6, 0], [6, 4], [0, 4]]
closed = true
openings = [ { at_m = 2.0, width_m = 1.0, top_m = 2.0 },
             { at_m = 7.0, width_m = 1.5, bottom_m = 0.9, top_m = 2.1 } ]
[[box]]
name = "table"
center = [3, 2]
size = [1.2, 0.6]
yaw_deg = 90
bottom_m = 0.7
top_m = 0.75
material = "dark"
[[pillar]]
name = "col"
center = [1, 3]
radius_m = 0.2
"""


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "plan.toml"
    p.write_text(text)
    return p


def test_good_plan(tmp_path: Path) -> None:
    w = load_world(write(tmp_path, GOOD))
    assert w.ceiling_m == 2.5 and w.name == "t"
    # 4 segments; the door splits segment 0 into 2 side pieces + a lintel; the window splits
    # segment 1 (at 7.0 - 6.0 = 1.0 m along it) into 2 sides, a piece below and one above
    assert len(w.walls) == 3 + 4 + 1 + 1
    door_lintel = [x for x in w.walls if x.bottom_m == 2.0]
    assert len(door_lintel) == 1 and door_lintel[0].p0 == (2.0, 0.0)
    sill = [x for x in w.walls if x.top_m == 0.9]
    assert sill[0].p0 == (6.0, 1.0) and sill[0].p1 == (6.0, 2.5)
    assert w.boxes[0].material == Material.DARK
    assert w.boxes[0].yaw_rad == pytest.approx(math.pi / 2)
    assert w.pillars[0].top_m == 2.5  # defaults to the ceiling


@pytest.mark.parametrize("text, key, words", [
    ("[[wall]]\nname = 'a'\n", "wall[0].points", "missing"),
    ("ceiling_m = 'high'\n", "ceiling_m", "expected a number"),
    ("[[wall]]\npoints = [[0, 0], [1, 0]]\ncolour = 'red'\n", "wall[0].colour", "unknown key"),
    ("[[wall]]\npoints = [[0, 0]]\n", "wall[0].points", "expected at least 2"),
    ("[[wall]]\npoints = [[0, 0], [1, 0]]\nbottom_m = 2.0\ntop_m = 1.0\n", "wall[0].bottom_m",
     "expected bottom below top"),
    ("[[box]]\ncenter = [0, 0]\nsize = [1, 1]\nbottom_m = 1\ntop_m = 0.5\n", "box[0].bottom_m",
     "bottom below top"),
    ("[[box]]\nsize = [1, 1]\n", "box[0].center", "missing"),
    ("[[pillar]]\ncenter = [0, 0]\nradius_m = -1\n", "pillar[0].radius_m", "> 0"),
    ("[[wall]]\npoints = [[0, 0], [1, 0]]\nmaterial = 'mirror'\n", "wall[0].material",
     "matte, dark, glass"),
    ("[[wall]]\npoints = [[0, 0], 'x']\n", "wall[0].points[1]", "expected a point"),
    ("[[wall]]\npoints = [[0, 0], [1, 0]]\nopenings = [{ at_m = 5.0, width_m = 1.0 }]\n",
     "wall[0].openings[0].at_m", "less than the wall's length"),
    ("[[wall]]\npoints = [[0, 0], [2, 0], [2, 2]]\nopenings = [{ at_m = 1.5, width_m = 1.0 }]\n",
     "wall[0].openings[0].width_m", "within one segment"),
    ("floor_m = 1.0\nceiling_m = 0.5\n", "ceiling_m", "above floor_m"),
    ("walls = 3\n", "walls", "unknown key"),
    ("[[wall]]\nname = 'x'\npoints = [[0, 0], [1, 0]]\n[[box]]\nname = 'x'\ncenter = [5, 5]\n"
     "size = [1, 1]\n", "(top level)", "duplicate name 'x'"),
    ("ceiling_m = [\n", "", "not valid TOML"),
])
def test_bad_plan_names_file_and_key(tmp_path: Path, text: str, key: str, words: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(WorldError) as err:
        load_world(path)
    msg = str(err.value)
    assert str(path) in msg
    assert key in msg
    assert words in msg


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(WorldError, match="no such file"):
        load_world(tmp_path / "nope.toml")


def test_transformed_moves_everything(tmp_path: Path) -> None:
    w = load_world(write(tmp_path, GOOD)).transformed(10.0, 0.0, math.pi / 2)
    # (6, 0) turns to (0, 6) and moves to (10, 6)
    assert any(math.dist(x.p1, (10.0, 6.0)) < 1e-9 for x in w.walls)
    assert w.pillars[0].center == pytest.approx((10 - 3, 1))

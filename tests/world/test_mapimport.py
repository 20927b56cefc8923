"""Import of a ROS map_server map generated here: a room with a block inside."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.mapimport import MapImportError, load_ros_map
from harness.raycast import cast_rays

RES = 0.05


def write_map(tmp_path: Path, binary: bool = True) -> Path:
    """A 4 m x 3 m room (one-cell walls) with a 0.5 m block; image row 0 is the north edge."""
    h, w = 60, 80
    img = np.full((h, w), 254, dtype=np.uint8)  # free
    img[0, :] = img[-1, :] = img[:, 0] = img[:, -1] = 0  # occupied border
    img[20:30, 50:60] = 0  # block: rows 20-29 from the top, columns 50-59
    img[40:45, 10:15] = 205  # unknown
    pgm = tmp_path / "room.pgm"
    if binary:
        pgm.write_bytes(b"P5\n# made by a test\n%d %d\n255\n" % (w, h) + img.tobytes())
    else:
        body = "\n".join(" ".join(str(v) for v in row) for row in img)
        pgm.write_text(f"P2\n{w} {h}\n255\n{body}\n")
    yaml = tmp_path / "room.yaml"
    yaml.write_text("image: room.pgm\nresolution: 0.05\norigin: [-1.0, -0.5, 0.0]\n"
                    "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return yaml


@pytest.mark.parametrize("binary", [True, False])
def test_import_merges_cells_into_few_walls(tmp_path: Path, binary: bool) -> None:
    world = load_ros_map(write_map(tmp_path, binary), ceiling_m=2.5)
    # outer face 4 + inner face 4 + block 4: runs of cells merge into single segments
    assert len(world.walls) == 12
    assert all(w.bottom_m == 0.0 and w.top_m == 2.5 for w in world.walls)
    xmin, ymin, xmax, ymax = world.bounds()
    assert (xmin, ymin, xmax, ymax) == pytest.approx((-1.0, -0.5, 3.0, 2.5))


def test_imported_map_ranges(tmp_path: Path) -> None:
    world = load_ros_map(write_map(tmp_path))
    # block spans columns 50-59 -> x in [-1 + 2.5, -1 + 3.0]; rows 20-29 from the top of a
    # 60-row image -> y in [-0.5 + 30 * 0.05, -0.5 + 40 * 0.05] = [1.0, 1.5]
    o = np.array([[0.0, 1.25, 1.0], [0.0, 1.25, 1.0], [0.0, 0.0, 1.0]])
    d = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0.0, -1, 0]])
    r = cast_rays(world, o, d).range_m
    # east to the block's west face at x = 1.5; west to the inner face x = -1 + 0.05;
    # south to the inner face y = -0.5 + 0.05
    np.testing.assert_allclose(r, [1.5, 0.95, 0.45])


def test_bad_map_yaml(tmp_path: Path) -> None:
    yaml = tmp_path / "bad.yaml"
    yaml.write_text("image: none.pgm\nresolution: 0.05\n")
    with pytest.raises(MapImportError, match="origin: missing"):
        load_ros_map(yaml)
    yaml.write_text("image: none.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(MapImportError, match="does not exist"):
        load_ros_map(yaml)


def test_floor_plan_with_ros_map(tmp_path: Path) -> None:
    from harness.world import WorldError, load_world

    write_map(tmp_path)
    plan = tmp_path / "plan.toml"
    plan.write_text('ros_map = "room.yaml"\nceiling_m = 2.4\n'
                    "[[box]]\nname = 'table'\ncenter = [0.5, 0.5]\nsize = [1, 1]\n"
                    "bottom_m = 0.7\ntop_m = 0.75\n")
    world = load_world(plan)
    assert len(world.walls) == 12 and world.walls[0].top_m == 2.4
    assert world.boxes[0].id == "table"
    plan.write_text('ros_map = "missing.yaml"\n')
    with pytest.raises(WorldError, match="ros_map"):
        load_world(plan)

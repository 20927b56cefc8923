"""Ray casting against ranges worked out by hand."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from harness.frames import MOUNT_H, MOUNT_V
from harness.raycast import NONE, RETURN, WEAK, ScannerView, cast_rays
from harness.world import Box, Material, Pillar, Wall, World

DEG = math.pi / 180.0


def scan(world: World, pose: tuple[float, ...], angles_deg: list[float], mount=MOUNT_H):
    view = ScannerView.fixed(world, mount, pose)
    r, weak = view.cast(np.zeros(len(angles_deg)), np.radians(angles_deg))
    return r, weak


def test_box_room_level(room: World) -> None:
    r, weak = scan(room, (5, 3, 1, 0, 0, 0), [0, 90, 180, -90, 45])
    # east wall 5 m ahead, north and south 3 m, west 5 m; 45 deg reaches y = 6 at 3 / sin 45
    np.testing.assert_allclose(r, [5, 3, 5, 3, 3 / math.sin(45 * DEG)])
    assert not weak.any()


def test_box_room_turned(room: World) -> None:
    # yaw 30: the front beam meets x = 10 after 5 / cos 30 (at y = 3 + 5 tan 30 = 5.89 < 6)
    r, _ = scan(room, (5, 3, 1, 0, 0, 30 * DEG), [0, 60])
    np.testing.assert_allclose(r, [5 / math.cos(30 * DEG), 3.0])


def test_box_room_off_centre(room: World) -> None:
    r, _ = scan(room, (2, 1, 1, 0, 0, math.pi), [0, 90, -90])
    # facing west: front 2 m to the west wall, left is south (1 m), right is north (5 m)
    np.testing.assert_allclose(r, [2, 1, 5])


def test_tilted_beam_hits_floor(room: World) -> None:
    p = 20 * DEG  # positive pitch = nose down in FLU with R = Rz Ry Rx
    r, _ = scan(room, (5, 3, 1, 0, p, 0), [0, 180])
    z_scanner = 1.0 + 0.10 * math.cos(p)
    assert r[0] == pytest.approx(z_scanner / math.sin(p))  # forward beam down to the floor
    # backward beam rises: reaches the west wall before the ceiling
    x_scanner = 5.0 + 0.10 * math.sin(p)
    assert r[1] == pytest.approx(x_scanner / math.cos(p))


def test_rolled_beam_hits_ceiling(make_room) -> None:
    room = make_room(x1=40.0, y1=40.0, ceiling=2.0)
    roll = 10 * DEG  # positive roll lifts the left beam
    r, _ = scan(room, (20, 20, 1, roll, 0, 0), [90])
    z_scanner = 1.0 + 0.10 * math.cos(roll)
    assert r[0] == pytest.approx((2.0 - z_scanner) / math.sin(roll))


def window_world(behind: float = 15.0) -> World:
    """An east wall at x = 10 with a window (sill 0.9, lintel 2.0) for y in [2, 4]."""
    walls = [Wall("east_low", (10, 2), (10, 4), 0.0, 0.9),
             Wall("east_high", (10, 2), (10, 4), 2.0, 3.0),
             Wall("east_a", (10, 0), (10, 2), 0, 3), Wall("east_b", (10, 4), (10, 6), 0, 3),
             Wall("behind", (behind, -10), (behind, 10), 0, 3)]
    return World("window", walls=tuple(walls))


def test_window_gap_and_sill() -> None:
    w = window_world()
    r_gap, _ = scan(w, (5, 3, 1.4, 0, 0, 0), [0])  # scanner at 1.5: through the window
    r_sill, _ = scan(w, (5, 3, 0.4, 0, 0, 0), [0])  # scanner at 0.5: the wall below the sill
    r_lintel, _ = scan(w, (5, 3, 2.2, 0, 0, 0), [0])  # scanner at 2.3: above the lintel
    assert r_gap[0] == pytest.approx(10.0)
    assert r_sill[0] == pytest.approx(5.0)
    assert r_lintel[0] == pytest.approx(5.0)


def test_window_from_file_openings(tmp_path) -> None:
    from harness.world import load_world

    f = tmp_path / "w.toml"
    f.write_text('[[wall]]\nname = "e"\npoints = [[10, 0], [10, 6]]\n'
                 "openings = [{ at_m = 2.0, width_m = 2.0, bottom_m = 0.9, top_m = 2.0 }]\n"
                 '[[wall]]\npoints = [[15, -10], [15, 10]]\n')
    w = load_world(f)
    assert scan(w, (5, 3, 1.4, 0, 0, 0), [0])[0][0] == pytest.approx(10.0)
    assert scan(w, (5, 3, 0.4, 0, 0, 0), [0])[0][0] == pytest.approx(5.0)
    assert scan(w, (5, 1, 1.4, 0, 0, 0), [0])[0][0] == pytest.approx(5.0)  # beside the window


def test_glass_gives_no_return() -> None:
    w = World("glass", walls=(Wall("pane", (10, -5), (10, 5), 0, 3, Material.GLASS),))
    hits = cast_rays(w, np.array([[5.0, 0, 1]]), np.array([[1.0, 0, 0]]))
    assert hits.range_m[0] == np.inf and hits.klass[0] == NONE
    # the beam goes on through the pane to what stands behind it
    w2 = replace(w, walls=(*w.walls, Wall("back", (12, -5), (12, 5), 0, 3)))
    assert cast_rays(w2, np.array([[5.0, 0, 1]]), np.array([[1.0, 0, 0]])).range_m[0] == 7.0


def test_dark_is_weak_at_long_range_only() -> None:
    w = World("dark", walls=(Wall("panel", (10, -5), (10, 5), 0, 3, Material.DARK),),
              dark_max_range_m=4.0)
    r, weak = scan(w, (5, 0, 1, 0, 0, 0), [0])
    assert r[0] == pytest.approx(5.0) and weak[0]
    r, weak = scan(w, (7, 0, 1, 0, 0, 0), [0])
    assert r[0] == pytest.approx(3.0) and not weak[0]
    hits = cast_rays(w, np.array([[5.0, 0, 1]]), np.array([[1.0, 0, 0]]))
    assert hits.klass[0] == WEAK and hits.material[0] == Material.DARK


def test_pillar(room: World) -> None:
    w = replace(room, pillars=(Pillar("p", (8, 3), 0.5, 0, 3),))
    r, _ = scan(w, (5, 3, 1, 0, 0, 0), [0])
    assert r[0] == pytest.approx(2.5)
    # a beam grazing at offset 0.3 from the axis meets the circle at 3 - sqrt(0.25 - 0.09)
    hits = cast_rays(w, np.array([[5.0, 3.3, 1.1]]), np.array([[1.0, 0, 0]]))
    assert hits.range_m[0] == pytest.approx(3 - math.sqrt(0.25 - 0.09))
    # a short pillar: a beam over it reaches the wall
    w = replace(room, pillars=(Pillar("p", (8, 3), 0.5, 0, 0.8),))
    assert scan(w, (5, 3, 1, 0, 0, 0), [0])[0][0] == pytest.approx(5.0)


def test_pillar_top_seen_from_above(room: World) -> None:
    w = replace(room, pillars=(Pillar("stool", (5, 3), 0.3, 0, 0.5),))
    r, _ = scan(w, (5, 3, 1, 0, 0, 0), [0], mount=MOUNT_V)
    assert r[0] == pytest.approx(1.05 - 0.5)


def test_rotated_box(room: World) -> None:
    w = replace(room, boxes=(Box("crate", (8, 3), (1, 1), 45 * DEG, 0, 2),))
    r, _ = scan(w, (5, 3, 1, 0, 0, 0), [0])
    assert r[0] == pytest.approx(3 - math.sqrt(0.5))


def test_vertical_scanner_sees_floor_walls_and_table(room: World) -> None:
    z = 1.0
    r, _ = scan(room, (5, 3, z, 0, 0, 0), [0, 45, 90, -90, 180], mount=MOUNT_V)
    h = z + 0.05  # CONTRACT.md: the vertical scanner sits 0.05 m above the body origin
    np.testing.assert_allclose(r, [h, h / math.cos(45 * DEG), 5, 5, 3 - h])
    w = replace(room, boxes=(Box("table", (5, 3), (1.6, 0.8), 0, 0.72, 0.76),))
    r, _ = scan(w, (5, 3, z, 0, 0, 0), [0, 30], mount=MOUNT_V)
    assert r[0] == pytest.approx(h - 0.76)
    # 30 deg forward the beam passes over the table's far edge (0.8 m ahead) and finds the floor
    assert (h - 0.76) * math.tan(30 * DEG) < 0.8
    assert r[1] == pytest.approx((h - 0.76) / math.cos(30 * DEG))


def test_vertical_scanner_tilts_with_airframe(room: World) -> None:
    p = 10 * DEG
    r, _ = scan(room, (5, 3, 1, 0, p, 0), [0], mount=MOUNT_V)
    # the down beam leans back by the pitch; origin height 1 + 0.05 cos p
    assert r[0] == pytest.approx((1 + 0.05 * math.cos(p)) / math.cos(p))


def test_beams_follow_the_pose_over_the_sweep(room: World) -> None:
    def pose_at(t: np.ndarray) -> np.ndarray:
        out = np.zeros((len(t), 6))
        out[:, :3] = (5, 3, 1)
        out[:, 5] = t * (math.pi / 2)  # 90 deg per second
        return out

    view = ScannerView(room, MOUNT_H, pose_at)
    r, _ = view.cast(np.array([0.0, 1.0]), np.zeros(2))
    np.testing.assert_allclose(r, [5.0, 3.0])  # the same beam angle, a quarter turn later


def test_max_range_and_no_return() -> None:
    w = World("open", walls=(Wall("far", (50, -5), (50, 5), 0, 3),), ceiling_m=1e9)
    hits = cast_rays(w, np.array([[0.0, 0, 1], [0.0, 0, 1]]), np.array([[1.0, 0, 0], [0, 1, 0]]),
                     max_range_m=30.0)
    assert list(hits.range_m) == [np.inf, np.inf]
    assert list(hits.klass) == [NONE, NONE]
    assert cast_rays(w, np.array([[0.0, 0, 1]]), np.array([[1.0, 0, 0]])).klass[0] == RETURN


def test_many_origins_match_single_casts(room: World) -> None:
    w = replace(room, pillars=(Pillar("p", (7, 2), 0.4, 0, 3),),
                boxes=(Box("b", (3, 4), (1, 0.5), 0.3, 0, 1.5),))
    rng = np.random.default_rng(0)
    o = np.column_stack([rng.uniform(0.5, 9.5, 200), rng.uniform(0.5, 5.5, 200),
                         rng.uniform(0.2, 2.8, 200)])
    d = rng.normal(size=(200, 3))
    together = cast_rays(w, o, d).range_m
    alone = np.array([cast_rays(w, o[i:i + 1], d[i:i + 1]).range_m[0] for i in range(200)])
    np.testing.assert_allclose(together, alone)


def test_large_batches_match_small_ones(room: World) -> None:
    rng = np.random.default_rng(1)
    n = 10_000  # more than one broadphase batch
    o = np.column_stack([rng.uniform(0.5, 9.5, n), rng.uniform(0.5, 5.5, n),
                         rng.uniform(0.2, 2.8, n)])
    d = rng.normal(size=(n, 3))
    big = cast_rays(room, o, d)
    small = [cast_rays(room, o[i:i + 500], d[i:i + 500]) for i in range(0, n, 500)]
    np.testing.assert_allclose(big.range_m, np.concatenate([s.range_m for s in small]))
    assert (big.material == np.concatenate([s.material for s in small])).all()


def test_no_beams(room: World) -> None:
    r, weak = ScannerView.fixed(room, MOUNT_H, (5, 3, 1, 0, 0, 0)).cast(np.zeros(0), np.zeros(0))
    assert r.shape == (0,) and weak.shape == (0,)

"""The compiled ray caster gives the numpy path's ranges, classes and materials bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_raycast_bench import building_200_walls

from harness import kernel, raycast
from harness.frames import MOUNT_H, MOUNT_V
from harness.raycast import ScannerView
from harness.world import Box, Material, Pillar, Wall, World

pytestmark = pytest.mark.skipif(not kernel.available(), reason="compiled kernel not built")

coord = st.floats(-8.0, 8.0, allow_nan=False)
material = st.sampled_from(list(Material))


@st.composite
def worlds(draw: st.DrawFn) -> World:
    """Walls, boxes and pillars of every material; round numbers on purpose (shared corners,
    beams through end points, equal ranges on two primitives: where the tie rule shows)."""
    walls = []
    for i in range(draw(st.integers(1, 10))):
        p0 = (draw(coord), draw(coord))
        p1 = (draw(coord), draw(coord))
        if p0 == p1:
            p1 = (p0[0] + 1.0, p0[1])
        z0 = draw(st.floats(0.0, 1.5))
        walls.append(Wall(f"w{i}", p0, p1, z0, z0 + draw(st.floats(0.05, 3.0)),
                          draw(material)))
    boxes = tuple(Box(f"b{i}", (draw(coord), draw(coord)),
                      (draw(st.floats(0.1, 2)), draw(st.floats(0.1, 2))),
                      draw(st.floats(-math.pi, math.pi)), 0.0, draw(st.floats(0.1, 3.0)),
                      draw(material)) for i in range(draw(st.integers(0, 3))))
    pillars = tuple(Pillar(f"p{i}", (draw(coord), draw(coord)), draw(st.floats(0.05, 1.0)), 0.0,
                           draw(st.floats(0.1, 3.0)), draw(material))
                    for i in range(draw(st.integers(0, 2))))
    return World("random", walls=tuple(walls), boxes=boxes, pillars=pillars,
                 floor_m=draw(st.floats(-1.0, 0.0)), ceiling_m=draw(st.floats(2.0, 4.0)),
                 floor_material=draw(material), ceiling_material=draw(material),
                 dark_max_range_m=draw(st.floats(0.5, 6.0)))


def both(world: World, o: np.ndarray, d: np.ndarray, max_range: float = np.inf):
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    fast = raycast._cast(world, o, d, max_range)
    slow = raycast._cast_numpy(world, o, d, max_range)
    return fast, slow


def assert_same(fast: raycast.RayHits, slow: raycast.RayHits) -> None:
    assert fast.range_m.tobytes() == slow.range_m.tobytes()  # bit for bit, inf included
    np.testing.assert_array_equal(fast.klass, slow.klass)
    np.testing.assert_array_equal(fast.material, slow.material)


@settings(max_examples=200, deadline=None)
@given(worlds(), st.tuples(coord, coord, st.floats(0.0, 3.0), st.floats(-0.4, 0.4),
                           st.floats(-0.4, 0.4), st.floats(-math.pi, math.pi)),
       st.sampled_from([MOUNT_H, MOUNT_V]), st.floats(1.0, 30.0) | st.just(math.inf))
def test_scans_match_the_numpy_path(world: World, pose, mount, max_range: float) -> None:
    view = ScannerView.fixed(world, mount, pose)
    angles = np.radians(np.arange(1081) * 0.25 - 135.0)
    o, d = view.rays(np.zeros_like(angles), angles)
    assert_same(*both(world, o, d, max_range))


@settings(max_examples=100, deadline=None)
@given(worlds(), st.integers(0, 2**32 - 1))
def test_scattered_and_steep_rays_match(world: World, seed: int) -> None:
    """Rays from anywhere in any direction, straight up and down among them."""
    rng = np.random.default_rng(seed)
    o = rng.uniform([-9, -9, -0.5], [9, 9, 3.5], (300, 3))
    d = rng.normal(size=(300, 3))
    d[:20, :2] = 0.0  # vertical: onto pillar tops, boxes, floor and ceiling
    d[20:40, 2] = 0.0  # level
    assert_same(*both(world, o, d))


def test_a_full_scan_in_the_200_wall_building_matches() -> None:
    world = building_200_walls()
    angles = np.radians(np.arange(1081) * 0.25 - 135.0)
    times = np.arange(1081) * (0.025 / 1440)
    for k in range(20):
        def pose_at(t: np.ndarray, k: int = k) -> np.ndarray:
            n = len(t)
            return np.column_stack([3.3 + 1.7 * k + 0.8 * t, 18.7 - 0.9 * k + 0.0 * t,
                                    np.full(n, 1.0), np.full(n, 0.05), np.full(n, -0.03),
                                    0.3 * k + 1.5 * t])
        o, d = ScannerView(world, MOUNT_H, pose_at).rays(times, angles)
        fast, slow = both(world, o, d)
        assert np.isfinite(fast.range_m).all()
        assert_same(fast, slow)


def test_equal_ranges_go_to_the_primitive_listed_last() -> None:
    """Two walls on one line, one matte and one dark: every beam hits both at the same range."""
    twins = (Wall("matte", (2, -5), (2, 5), 0, 3, Material.MATTE),
             Wall("dark", (2, -5), (2, 5), 0, 3, Material.DARK))
    for walls, want in ((twins, Material.DARK), (twins[::-1], Material.MATTE)):
        world = World("twins", walls=walls, ceiling_m=3.0, dark_max_range_m=100.0)
        o = np.tile([0.0, 0.0, 1.0], (50, 1))
        ang = np.linspace(-1.0, 1.0, 50)
        d = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(50)])
        fast, slow = both(world, o, d)
        assert_same(fast, slow)
        assert (fast.material == want).all()

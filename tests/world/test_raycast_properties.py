"""Properties of the ray caster: no range beyond a brute-force wall hit, rigid-motion invariance."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from harness.frames import MOUNT_H, MOUNT_V
from harness.raycast import ScannerView, cast_rays
from harness.world import Box, Material, Pillar, Wall, World

coord = st.floats(-8.0, 8.0, allow_nan=False)
height = st.floats(0.0, 3.0, allow_nan=False)


@st.composite
def walls(draw: st.DrawFn) -> Wall:
    p0 = (draw(coord), draw(coord))
    ang = draw(st.floats(0, 2 * math.pi))
    length = draw(st.floats(0.2, 8.0))
    z0, z1 = sorted((draw(height), draw(height)))
    if z1 - z0 < 0.05:
        z1 = z0 + 0.05
    return Wall("w", p0, (p0[0] + length * math.cos(ang), p0[1] + length * math.sin(ang)), z0, z1)


@st.composite
def worlds(draw: st.DrawFn) -> World:
    ws = draw(st.lists(walls(), min_size=1, max_size=12))
    ws = tuple(Wall(f"w{i}", w.p0, w.p1, w.bottom_m, w.top_m) for i, w in enumerate(ws))
    boxes = tuple(Box(f"b{i}", (draw(coord), draw(coord)), (draw(st.floats(0.1, 2)),
                                                              draw(st.floats(0.1, 2))),
                      draw(st.floats(-math.pi, math.pi)), 0.0, draw(st.floats(0.1, 3.0)))
                  for i in range(draw(st.integers(0, 3))))
    pillars = tuple(Pillar(f"p{i}", (draw(coord), draw(coord)), draw(st.floats(0.05, 1.0)), 0.0,
                           draw(st.floats(0.1, 3.0))) for i in range(draw(st.integers(0, 2))))
    return World("random", walls=ws, boxes=boxes, pillars=pillars, floor_m=-50.0,
                 ceiling_m=50.0)


def brute_force_wall(w: Wall, o: np.ndarray, d: np.ndarray) -> float:
    """Distance along the ray to wall `w`, by plain algebra on one wall."""
    (x0, y0), (x1, y1) = w.p0, w.p1
    ex, ey = x1 - x0, y1 - y0
    den = d[0] * ey - d[1] * ex
    if abs(den) < 1e-12:
        return math.inf
    qx, qy = x0 - o[0], y0 - o[1]
    t = (qx * ey - qy * ex) / den
    s = (qx * d[1] - qy * d[0]) / den
    z = o[2] + t * d[2]
    if t > 1e-9 and 0 <= s <= 1 and w.bottom_m <= z <= w.top_m:
        return t
    return math.inf


def off_every_wall_plane(world: World, x: float, y: float) -> bool:
    """A scanner standing in a wall's plane sees it edge-on: a degenerate case left out."""
    for w in world.walls:
        (x0, y0), (x1, y1) = w.p0, w.p1
        if abs((x1 - x0) * (y - y0) - (y1 - y0) * (x - x0)) / w.length_m < 1e-3:
            return False
    return True


# Hypothesis favours round numbers, which put beams exactly through wall end points and edges,
# where rounding decides hit or miss. An odd offset keeps poses off those measure-zero cases.
poses = st.tuples(coord, coord, st.floats(0.2, 2.8), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3),
                  st.floats(-math.pi, math.pi)).map(
    lambda p: (p[0] + 0.0123457, p[1] + 0.0234571, p[2] + 0.0034567, p[3], p[4], p[5] + 1.2345e-4))


@settings(max_examples=150, deadline=None)
@given(worlds(), poses)
def test_range_never_exceeds_any_wall_hit(world: World, pose: tuple[float, ...]) -> None:
    angles = np.radians(np.linspace(-135, 135, 91))
    view = ScannerView.fixed(world, MOUNT_H, pose)
    origins, dirs = view.rays(np.zeros_like(angles), angles)
    ranges = cast_rays(world, origins, dirs).range_m
    # glass floor and ceiling let beams go on forever: only the walls can answer
    walls_only = World("w", walls=world.walls, floor_m=-50, ceiling_m=50,
                       floor_material=Material.GLASS, ceiling_material=Material.GLASS)
    only_walls = cast_rays(walls_only, origins, dirs).range_m
    for i in range(len(angles)):
        brute = min(brute_force_wall(w, origins[i], dirs[i]) for w in world.walls)
        assert ranges[i] <= brute + 1e-9
        # with the walls alone, the caster finds exactly the nearest wall
        if math.isinf(brute):
            assert math.isinf(only_walls[i])
        else:
            assert abs(only_walls[i] - brute) <= 1e-9 * max(1.0, brute)


@settings(max_examples=100, deadline=None)
@given(worlds(), poses, coord, coord)
def test_translation_changes_no_range(world: World, pose: tuple[float, ...], tx: float,
                                      ty: float) -> None:
    assume(off_every_wall_plane(world, pose[0], pose[1]))
    angles = np.radians(np.linspace(-120, 120, 61))
    for mount in (MOUNT_H, MOUNT_V):
        a = ScannerView.fixed(world, mount, pose).cast(np.zeros_like(angles), angles)
        moved = (pose[0] + tx, pose[1] + ty, *pose[2:])
        b = ScannerView.fixed(world.transformed(tx, ty, 0.0), mount, moved).cast(
            np.zeros_like(angles), angles)
        np.testing.assert_allclose(a[0], b[0], rtol=1e-7, atol=1e-7)


@settings(max_examples=100, deadline=None)
@given(worlds(), poses, st.floats(-math.pi, math.pi))
def test_rotation_changes_no_range(world: World, pose: tuple[float, ...], yaw: float) -> None:
    assume(off_every_wall_plane(world, pose[0], pose[1]))
    angles = np.radians(np.linspace(-120, 120, 61))
    c, s = math.cos(yaw), math.sin(yaw)
    x, y = pose[0], pose[1]
    turned = (c * x - s * y, s * x + c * y, pose[2], pose[3], pose[4], pose[5] + yaw)
    for mount in (MOUNT_H, MOUNT_V):
        a = ScannerView.fixed(world, mount, pose).cast(np.zeros_like(angles), angles)
        b = ScannerView.fixed(world.transformed(0.0, 0.0, yaw), mount, turned).cast(
            np.zeros_like(angles), angles)
        np.testing.assert_allclose(a[0], b[0], rtol=1e-6, atol=1e-6)

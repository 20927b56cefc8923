"""Collision of the vehicle, a vertical cylinder, with the world.

The cylinder stands on its bottom centre `pos` (the vehicle's body origin, at the landing gear)
and reaches `height` above it. Touching the floor is not a collision (a landed vehicle stands on
it); going below it by more than `FLOOR_TOLERANCE_M` is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.world.model import World

FLOOR_TOLERANCE_M = 0.02
# Broadphase: a plan grid of this cell size (m) lists what could touch a cylinder in each cell.
CELL_M = 1.0
# Every footprint is widened by this much beyond the radius, so rounding never hides a contact.
MARGIN_M = 0.05


@dataclass(frozen=True)
class Hit:
    """What the vehicle hit: `kind` is wall, box, pillar, floor or ceiling; `id` names it."""

    kind: str
    id: str
    penetration_m: float

    def __str__(self) -> str:
        return f"{self.kind} {self.id!r} (by {self.penetration_m:.3f} m)"


def _overlap_z(z: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (z[:, 0] < hi) & (z[:, 1] > lo)


class _Grid:
    """Which plan cells anything of a world comes within `reach` of (its footprint's bounding
    box widened by `reach`). A cell not listed has nothing a cylinder of radius < `reach` there
    could touch, so the exact test can be skipped: it would find no positive penetration."""

    def __init__(self, world: World, reach: float) -> None:
        arr = world.arrays
        boxes = []  # (xmin, ymin, xmax, ymax) of every footprint
        for x0, y0, x1, y1 in arr.wall_seg.tolist():
            boxes.append((min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1)))
        for corners in arr.box_corners.tolist():
            xs, ys = [c[0] for c in corners], [c[1] for c in corners]
            boxes.append((min(xs), min(ys), max(xs), max(ys)))
        for (cx, cy), r in zip(arr.pil_center.tolist(), arr.pil_radius.tolist(), strict=True):
            boxes.append((cx - r, cy - r, cx + r, cy + r))
        self.cells: set[tuple[int, int]] = set()
        self.everywhere = False
        for x0, y0, x1, y1 in boxes:
            span = (x1 - x0 + 2 * reach) / CELL_M * (y1 - y0 + 2 * reach) / CELL_M
            if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or span > 1e6:
                self.everywhere = True  # nothing to gain: always test exactly
                return
            for i in range(math.floor((x0 - reach) / CELL_M), math.floor((x1 + reach) / CELL_M) + 1):
                for j in range(math.floor((y0 - reach) / CELL_M),
                               math.floor((y1 + reach) / CELL_M) + 1):
                    self.cells.add((i, j))

    def near(self, x: float, y: float) -> bool:
        if self.everywhere or not (math.isfinite(x) and math.isfinite(y)):
            return True
        return (math.floor(x / CELL_M), math.floor(y / CELL_M)) in self.cells


_GRIDS: dict[tuple[int, float], tuple[World, _Grid]] = {}


def _grid(world: World, radius: float) -> _Grid:
    key = (id(world), radius)
    got = _GRIDS.get(key)
    if got is None or got[0] is not world:
        if len(_GRIDS) > 64:
            _GRIDS.clear()
        got = (world, _Grid(world, abs(radius) + MARGIN_M))
        _GRIDS[key] = got
    return got[1]


def collision(world: World, pos: np.ndarray | tuple[float, float, float], radius: float,
              height: float) -> Hit | None:
    """The deepest intersection of the cylinder with anything in `world`, or None."""
    x, y, z = map(float, pos)
    lo, hi = z, z + height
    best: Hit | None = None
    if not _grid(world, radius).near(x, y):
        # Far from every wall, box and pillar: only the floor and the ceiling can be touched.
        if lo < world.floor_m - FLOOR_TOLERANCE_M:
            best = Hit("floor", "floor", world.floor_m - lo) if world.floor_m - lo > 0.0 else None
        if hi > world.ceiling_m:
            pen = hi - world.ceiling_m
            if pen > 0.0 and (best is None or pen > best.penetration_m):
                best = Hit("ceiling", "ceiling", pen)
        return best
    arr = world.arrays

    def keep(kind: str, ident: str, pen: float) -> None:
        nonlocal best
        if pen > 0.0 and (best is None or pen > best.penetration_m):
            best = Hit(kind, ident, pen)

    if lo < world.floor_m - FLOOR_TOLERANCE_M:
        keep("floor", "floor", world.floor_m - lo)
    if hi > world.ceiling_m:
        keep("ceiling", "ceiling", hi - world.ceiling_m)

    if len(world.walls):
        seg = arr.wall_seg
        a, b = seg[:, :2], seg[:, 2:]
        ab = b - a
        p = np.array([x, y])
        denom = np.maximum((ab * ab).sum(1), 1e-18)
        s = np.clip(((p - a) * ab).sum(1) / denom, 0.0, 1.0)
        d = np.hypot(*(a + s[:, None] * ab - p).T)
        pen = np.where(_overlap_z(arr.wall_z, lo, hi), radius - d, -np.inf)
        i = int(np.argmax(pen))
        keep("wall", world.walls[i].id, float(pen[i]))

    if len(world.boxes):
        rel = np.array([x, y]) - arr.box_center
        c, s = arr.box_cs[:, 0], arr.box_cs[:, 1]
        u = c * rel[:, 0] + s * rel[:, 1]
        v = -s * rel[:, 0] + c * rel[:, 1]
        du = np.maximum(np.abs(u) - arr.box_half[:, 0], 0.0)
        dv = np.maximum(np.abs(v) - arr.box_half[:, 1], 0.0)
        d = np.hypot(du, dv)
        pen = np.where(_overlap_z(arr.box_z, lo, hi), radius - d, -np.inf)
        i = int(np.argmax(pen))
        keep("box", world.boxes[i].id, float(pen[i]))

    if len(world.pillars):
        d = np.hypot(*(arr.pil_center - np.array([x, y])).T) - arr.pil_radius
        pen = np.where(_overlap_z(arr.pil_z, lo, hi), radius - d, -np.inf)
        i = int(np.argmax(pen))
        keep("pillar", world.pillars[i].id, float(pen[i]))

    return best


def clearance(world: World, x: float, y: float, z_lo: float, z_hi: float) -> tuple[float, str]:
    """Plan distance from (x, y) to the nearest wall, box or pillar overlapping [z_lo, z_hi].

    Returns (distance in metres, id of the nearest thing); (inf, "") if nothing overlaps.
    """
    best, name = np.inf, ""
    arr = world.arrays
    p = np.array([x, y])
    if len(world.walls):
        a, ab = arr.wall_seg[:, :2], arr.wall_seg[:, 2:] - arr.wall_seg[:, :2]
        s = np.clip(((p - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-18), 0.0, 1.0)
        d = np.where(_overlap_z(arr.wall_z, z_lo, z_hi), np.hypot(*(a + s[:, None] * ab - p).T),
                     np.inf)
        i = int(np.argmin(d))
        if d[i] < best:
            best, name = float(d[i]), world.walls[i].id
    if len(world.boxes):
        rel = p - arr.box_center
        c, s = arr.box_cs[:, 0], arr.box_cs[:, 1]
        du = np.maximum(np.abs(c * rel[:, 0] + s * rel[:, 1]) - arr.box_half[:, 0], 0.0)
        dv = np.maximum(np.abs(-s * rel[:, 0] + c * rel[:, 1]) - arr.box_half[:, 1], 0.0)
        d = np.where(_overlap_z(arr.box_z, z_lo, z_hi), np.hypot(du, dv), np.inf)
        i = int(np.argmin(d))
        if d[i] < best:
            best, name = float(d[i]), world.boxes[i].id
    if len(world.pillars):
        d = np.hypot(*(arr.pil_center - p).T) - arr.pil_radius
        d = np.where(_overlap_z(arr.pil_z, z_lo, z_hi), np.maximum(d, 0.0), np.inf)
        i = int(np.argmin(d))
        if d[i] < best:
            best, name = float(d[i]), world.pillars[i].id
    return best, name

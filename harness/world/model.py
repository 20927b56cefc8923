"""The world's geometry: walls, boxes, pillars, floor and ceiling, each with a material.

Coordinates are world ENU (x east, y north, z up), metres. A wall is a vertical rectangle
standing on a plan segment between a bottom and a top height; a box is a rectangle in plan
(rotated by a yaw) between two heights; a pillar is a vertical cylinder. The floor and the
ceiling are horizontal planes covering the whole plan.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np


class WorldError(ValueError):
    """A floor plan that cannot be used, with where (file, key) and what was expected."""


class Material(enum.IntEnum):
    """How a surface answers a laser beam."""

    MATTE = 0  # a normal return
    DARK = 1  # a return near by, a weak (low-intensity error) return beyond dark_max_range_m
    GLASS = 2  # no return: the beam passes through

    @classmethod
    def parse(cls, text: str) -> Material:
        """The material named `text` (`matte`, `dark` or `glass`)."""
        return cls[text.upper()]


MATERIAL_NAMES = tuple(m.name.lower() for m in Material)


@dataclass(frozen=True)
class Wall:
    """A vertical rectangle over the plan segment p0-p1, from bottom_m to top_m."""

    id: str
    p0: tuple[float, float]
    p1: tuple[float, float]
    bottom_m: float
    top_m: float
    material: Material = Material.MATTE

    @property
    def length_m(self) -> float:
        """The wall's length in plan."""
        return math.dist(self.p0, self.p1)


@dataclass(frozen=True)
class Box:
    """A rectangle in plan (centre, size along its own x and y, yaw) from bottom_m to top_m."""

    id: str
    center: tuple[float, float]
    size: tuple[float, float]
    yaw_rad: float
    bottom_m: float
    top_m: float
    material: Material = Material.MATTE

    def corners(self) -> np.ndarray:
        """The four plan corners, counter-clockwise, as a (4, 2) array."""
        hx, hy = self.size[0] / 2.0, self.size[1] / 2.0
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.asarray(self.center)


@dataclass(frozen=True)
class Pillar:
    """A vertical cylinder of `radius_m` around `center`, from bottom_m to top_m."""

    id: str
    center: tuple[float, float]
    radius_m: float
    bottom_m: float
    top_m: float
    material: Material = Material.MATTE


def _rotate(p: tuple[float, float], c: float, s: float, tx: float, ty: float) -> tuple[float, float]:
    return (c * p[0] - s * p[1] + tx, s * p[0] + c * p[1] + ty)


@dataclass(frozen=True)
class World:
    """A floor plan: what the scanners see and what the vehicle can hit."""

    name: str
    walls: tuple[Wall, ...] = ()
    boxes: tuple[Box, ...] = ()
    pillars: tuple[Pillar, ...] = ()
    floor_m: float = 0.0
    ceiling_m: float = 3.0
    floor_material: Material = Material.MATTE
    ceiling_material: Material = Material.MATTE
    dark_max_range_m: float = 4.0
    source: str = field(default="<memory>", compare=False)

    def transformed(self, tx: float, ty: float, yaw_rad: float) -> World:
        """This world rotated by `yaw_rad` about the origin, then translated by (tx, ty)."""
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        walls = tuple(replace(w, p0=_rotate(w.p0, c, s, tx, ty), p1=_rotate(w.p1, c, s, tx, ty))
                      for w in self.walls)
        boxes = tuple(replace(b, center=_rotate(b.center, c, s, tx, ty), yaw_rad=b.yaw_rad + yaw_rad)
                      for b in self.boxes)
        pillars = tuple(replace(p, center=_rotate(p.center, c, s, tx, ty)) for p in self.pillars)
        return replace(self, walls=walls, boxes=boxes, pillars=pillars)

    def plan_boxes(self) -> list[tuple[tuple, tuple, float, tuple]]:
        """The walls and boxes as cubes to draw (the recording's floor plan): centre xyz, size
        xyz, yaw and rgba each, walls 5 cm thick and coloured by material."""
        colours = {0: (0.2, 0.2, 0.2, 0.9), 1: (0.5, 0.25, 0.6, 0.9), 2: (0.25, 0.65, 0.85, 0.35)}
        boxes = []
        for w in self.walls:
            (x0, y0), (x1, y1) = w.p0, w.p1
            length = math.hypot(x1 - x0, y1 - y0)
            zc, h = (w.bottom_m + w.top_m) / 2, w.top_m - w.bottom_m
            boxes.append((((x0 + x1) / 2, (y0 + y1) / 2, zc), (length, 0.05, h),
                          math.atan2(y1 - y0, x1 - x0), colours.get(int(w.material), colours[0])))
        for b in self.boxes:
            boxes.append(((b.center[0], b.center[1], (b.bottom_m + b.top_m) / 2),
                          (b.size[0], b.size[1], b.top_m - b.bottom_m), b.yaw_rad,
                          (0.85, 0.64, 0.25, 0.8)))
        return boxes

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of everything in plan."""
        pts = [np.asarray([w.p0, w.p1]) for w in self.walls]
        pts += [b.corners() for b in self.boxes]
        pts += [np.asarray([[p.center[0] - p.radius_m, p.center[1] - p.radius_m],
                            [p.center[0] + p.radius_m, p.center[1] + p.radius_m]])
                for p in self.pillars]
        if not pts:
            return (0.0, 0.0, 0.0, 0.0)
        allp = np.concatenate(pts)
        return (float(allp[:, 0].min()), float(allp[:, 1].min()),
                float(allp[:, 0].max()), float(allp[:, 1].max()))

    @cached_property
    def arrays(self) -> WorldArrays:
        """The geometry packed into numpy arrays for ray casting and collision checks."""
        return WorldArrays.build(self)


@dataclass(frozen=True)
class WorldArrays:
    """Column arrays of a world's primitives (one row per wall, box or pillar)."""

    wall_seg: np.ndarray  # (W, 4): x0, y0, x1, y1
    wall_z: np.ndarray  # (W, 2): bottom, top
    wall_mat: np.ndarray  # (W,) int8
    box_center: np.ndarray  # (B, 2)
    box_half: np.ndarray  # (B, 2)
    box_cs: np.ndarray  # (B, 2): cos(yaw), sin(yaw)
    box_z: np.ndarray  # (B, 2)
    box_mat: np.ndarray  # (B,)
    box_corners: np.ndarray  # (B, 4, 2)
    pil_center: np.ndarray  # (P, 2)
    pil_radius: np.ndarray  # (P,)
    pil_z: np.ndarray  # (P, 2)
    pil_mat: np.ndarray  # (P,)
    wall_cols: tuple[np.ndarray, ...] = ()  # contiguous x0, y0, ex, ey, bottom, top (W,) each

    @staticmethod
    def build(world: World) -> WorldArrays:
        """Pack `world`."""
        w, b, p = world.walls, world.boxes, world.pillars
        seg = np.array([[*x.p0, *x.p1] for x in w], dtype=float).reshape(-1, 4)
        wz = np.array([[x.bottom_m, x.top_m] for x in w], dtype=float).reshape(-1, 2)
        cols = tuple(np.ascontiguousarray(c) for c in (
            seg[:, 0], seg[:, 1], seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1], wz[:, 0], wz[:, 1]))
        return WorldArrays(
            wall_cols=cols,
            wall_seg=np.array([[*x.p0, *x.p1] for x in w], dtype=float).reshape(-1, 4),
            wall_z=np.array([[x.bottom_m, x.top_m] for x in w], dtype=float).reshape(-1, 2),
            wall_mat=np.array([int(x.material) for x in w], dtype=np.int8),
            box_center=np.array([x.center for x in b], dtype=float).reshape(-1, 2),
            box_half=np.array([x.size for x in b], dtype=float).reshape(-1, 2) / 2.0,
            box_cs=np.array([[math.cos(x.yaw_rad), math.sin(x.yaw_rad)] for x in b],
                            dtype=float).reshape(-1, 2),
            box_z=np.array([[x.bottom_m, x.top_m] for x in b], dtype=float).reshape(-1, 2),
            box_mat=np.array([int(x.material) for x in b], dtype=np.int8),
            box_corners=np.array([x.corners() for x in b], dtype=float).reshape(-1, 4, 2),
            pil_center=np.array([x.center for x in p], dtype=float).reshape(-1, 2),
            pil_radius=np.array([x.radius_m for x in p], dtype=float),
            pil_z=np.array([[x.bottom_m, x.top_m] for x in p], dtype=float).reshape(-1, 2),
            pil_mat=np.array([int(x.material) for x in p], dtype=np.int8),
        )

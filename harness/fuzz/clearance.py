"""How far a scenario's mission keeps from the world: the check of the generator's guarantee,
by plain geometry and independent of how the building was built.

The mission's legs are the climb at the start, each leg between waypoints and the descent at
the last one. A leg's band runs from `VERTICAL_CLEARANCE_M` below its lowest point to the body's
top plus `VERTICAL_CLEARANCE_M` above its highest (from the floor for the climb and the descent);
every wall, box and pillar overlapping the band counts, at its plan distance from the leg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from harness.fuzz.draw import VERTICAL_CLEARANCE_M
from harness.scenario import Scenario

Point = tuple[float, float]


@dataclass(frozen=True)
class Nearest:
    distance_m: float
    what: str  # the thing's id
    leg: int  # 0: the climb, 1..n: to waypoint n, n+1: the descent


def _seg_point(a: Point, b: Point, p: Point) -> float:
    ax, ay = b[0] - a[0], b[1] - a[1]
    d2 = ax * ax + ay * ay
    t = 0.0 if d2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / d2))
    return math.dist(p, (a[0] + t * ax, a[1] + t * ay))


def _cross(o: Point, a: Point, b: Point) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _intersect(a: Point, b: Point, c: Point, d: Point) -> bool:
    d1, d2 = _cross(c, d, a), _cross(c, d, b)
    d3, d4 = _cross(a, b, c), _cross(a, b, d)
    return (d1 > 0) != (d2 > 0) and (d3 > 0) != (d4 > 0) and 0 not in (d1, d2, d3, d4)


def seg_seg(a: Point, b: Point, c: Point, d: Point) -> float:
    """Plan distance between segments a-b and c-d."""
    if _intersect(a, b, c, d):
        return 0.0
    return min(_seg_point(a, b, c), _seg_point(a, b, d), _seg_point(c, d, a), _seg_point(c, d, b))


def _inside(poly: list[Point], p: Point) -> bool:
    signs = [_cross(poly[i], poly[(i + 1) % len(poly)], p) for i in range(len(poly))]
    return all(s >= 0 for s in signs) or all(s <= 0 for s in signs)


def nearest(sc: Scenario, body_m: float | None = None) -> Nearest:
    """The closest any leg of the mission comes to anything in its band."""
    w = sc.world
    body = sc.airframe.collision_height_m if body_m is None else body_m
    pts = [(sc.start.x, sc.start.y, sc.mission.takeoff_height_m)]
    pts += [(p.x, p.y, p.z) for p in sc.mission.waypoints]
    legs = [((pts[0][:2], pts[0][:2]), w.floor_m, pts[0][2] + body + VERTICAL_CLEARANCE_M)]
    for a, b in zip(pts, pts[1:], strict=False):
        legs.append(((a[:2], b[:2]), min(a[2], b[2]) - VERTICAL_CLEARANCE_M,
                     max(a[2], b[2]) + body + VERTICAL_CLEARANCE_M))
    legs.append(((pts[-1][:2], pts[-1][:2]), w.floor_m, pts[-1][2] + body + VERTICAL_CLEARANCE_M))
    best = Nearest(math.inf, "", -1)
    for k, ((a, b), lo, hi) in enumerate(legs):
        for x in w.walls:
            if x.bottom_m < hi and x.top_m > lo:
                best = min(best, Nearest(seg_seg(a, b, x.p0, x.p1), x.id, k), key=_d)
        for bx in w.boxes:
            if bx.bottom_m < hi and bx.top_m > lo:
                poly = [tuple(c) for c in bx.corners().tolist()]
                d = 0.0 if _inside(poly, a) else min(
                    seg_seg(a, b, poly[i], poly[(i + 1) % 4]) for i in range(4))
                best = min(best, Nearest(d, bx.id, k), key=_d)
        for p in w.pillars:
            if p.bottom_m < hi and p.top_m > lo:
                d = max(_seg_point(a, b, p.center) - p.radius_m, 0.0)
                best = min(best, Nearest(d, p.id, k), key=_d)
    return best


def _d(n: Nearest) -> float:
    return n.distance_m

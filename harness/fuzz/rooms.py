"""Floor plans built from numbers so that a mission through them keeps its clearance by
construction.

A building is a chain of rectangular rooms along its own x axis (a narrow one is a corridor),
each joined to the next by a doorway in the wall they share. Every room keeps a furniture strip
along its south and north walls (depth 0 when it has none). The mission stays inside each
room's *inner region*: the room shrunk by the clearance and the strips (and cut by its chamfers),
a convex polygon, so a straight leg between two of its points keeps the clearance from every
wall and from everything in the strips. It crosses a doorway on a straight leg from `c` before
the wall to `c` after it, at least `c` from both jambs (the doorway is at least `2c` wide). Low
furniture (tables) stands under the flight band and away from the take-off and landing spots.

Lengths are whole centimetres until `Building.world` turns them into metres.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from harness.world.model import Box, Material, Pillar, Wall, World

Point = tuple[float, float]
CORNERS = ("sw", "se", "nw", "ne")


@dataclass(frozen=True)
class Item:
    """Furniture in a strip: `kind` shelf, cabinet, pillar, screen (off the grid) or diagonal
    (a 45 degree screen); `angle` (deg) only for screens."""

    kind: str
    gap: int  # cm before it along the strip
    length: int  # cm along the wall
    top: int  # cm
    material: str = "matte"
    angle: int = 0


@dataclass(frozen=True)
class Table:
    """Low furniture standing free in a room: fractions (0-100) of where, its size and top."""

    u: int
    v: int
    length: int
    width: int
    top: int
    slab: bool  # a tabletop on legs (4 cm thick) rather than a solid low box


@dataclass(frozen=True)
class RoomSpec:
    length: int  # cm along x, beyond 2c
    free_y: int  # cm of depth beyond 2c and the strips
    strip_s: int  # cm (0: no strip)
    strip_n: int
    finish_s: str  # plain | dark | window | glass
    finish_n: str
    items_s: tuple[Item, ...] = ()
    items_n: tuple[Item, ...] = ()
    tables: tuple[Table, ...] = ()
    interior: tuple[tuple[int, int, int], ...] = ()  # waypoints as (vertex, u, v) fan samples


@dataclass(frozen=True)
class DoorSpec:
    at: int  # 0-100: where along the inner range of the room before it
    offset: int  # 0-100: where the next room sits against the doorway
    extra: int  # 0-100: how much wider than 2c, of what fits
    top: int  # cm


@dataclass(frozen=True)
class Room:
    x0: int
    x1: int
    y0: int
    y1: int
    spec: RoomSpec
    chamfer: tuple[tuple[str, int], ...] = ()  # (corner, leg cm)

    def k(self, corner: str) -> int:
        return dict(self.chamfer).get(corner, 0)

    def inner(self, c: float) -> list[Point]:
        """The inner region at clearance `c` (cm): a convex polygon, counter-clockwise."""
        s = self.spec
        poly = [(self.x0 + c, self.y0 + s.strip_s + c), (self.x1 - c, self.y0 + s.strip_s + c),
                (self.x1 - c, self.y1 - s.strip_n - c), (self.x0 + c, self.y1 - s.strip_n - c)]
        r2 = math.sqrt(2.0)
        for corner, k in self.chamfer:
            sx = 1.0 if corner[1] == "w" else -1.0  # x grows away from the corner
            sy = 1.0 if corner[0] == "s" else -1.0
            cx = self.x0 if sx > 0 else self.x1
            cy = self.y0 if sy > 0 else self.y1
            poly = clip(poly, lambda p, cx=cx, cy=cy, sx=sx, sy=sy, k=k:
                        sx * (p[0] - cx) + sy * (p[1] - cy) - (k + c * r2))
        return poly


def clip(poly: list[Point], f: Callable[[Point], float]) -> list[Point]:
    """The convex polygon `poly` cut to where the affine function `f` is >= 0."""
    out: list[Point] = []
    for i, p in enumerate(poly):
        q = poly[(i + 1) % len(poly)]
        fp, fq = f(p), f(q)
        if fp >= 0:
            out.append(p)
        if (fp >= 0) != (fq >= 0):
            t = fp / (fp - fq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def centroid(poly: list[Point]) -> Point:
    """The area centroid of a convex polygon (inside it)."""
    a = cx = cy = 0.0
    for i, p in enumerate(poly):
        q = poly[(i + 1) % len(poly)]
        cross = p[0] * q[1] - q[0] * p[1]
        a += cross
        cx += (p[0] + q[0]) * cross
        cy += (p[1] + q[1]) * cross
    if abs(a) < 1e-9:
        n = len(poly)
        return (sum(p[0] for p in poly) / n, sum(p[1] for p in poly) / n)
    return (cx / (3 * a), cy / (3 * a))


def fan_point(poly: list[Point], sample: tuple[int, int, int]) -> Point:
    """A point of the convex polygon: in the triangle (centroid, vertex j, vertex j+1) at
    weights u, v (percent, u + v <= 100). (0, 0, 0) is the centroid."""
    j, u, v = sample
    c = centroid(poly)
    p, q = poly[j % len(poly)], poly[(j + 1) % len(poly)]
    a, b = u / 100.0, v / 100.0
    return (c[0] + a * (p[0] - c[0]) + b * (q[0] - c[0]), c[1] + a * (p[1] - c[1]) + b * (q[1] - c[1]))


def nearest_cm(p: Point) -> Point:
    """`p` rounded to whole cm (points are drawn in a region 1 cm inside the bound, so the
    rounded point stays inside the bound)."""
    return (float(round(p[0])), float(round(p[1])))


@dataclass(frozen=True)
class Building:
    """A chain of rooms, doorways between them, and the mission's points in the building frame."""

    rooms: tuple[Room, ...]
    doors: tuple[tuple[float, float, float, int], ...]  # (x, y centre, width, top) in cm
    clearance: int  # cm
    ceiling: int  # cm
    start: Point
    waypoints: tuple[Point, ...]  # cm, in flying order, the last one the landing spot

    def world(self, name: str, yaw_rad: float) -> World:
        """The building as a `World` in metres, turned by `yaw_rad` about the origin."""
        walls: list[Wall] = []
        boxes: list[Box] = []
        pillars: list[Pillar] = []
        for i, room in enumerate(self.rooms):
            walls += _room_walls(self, i, room)
            for side in ("s", "n"):
                b, p, w = _strip(self, i, room, side)
                boxes += b
                pillars += p
                walls += w
            boxes += _tables(self, i, room)
        for i, (x, y, w, top) in enumerate(self.doors):
            walls += _door_wall(self, i, x, y, w, top)
        plain = World(name=name, walls=tuple(walls), boxes=tuple(boxes), pillars=tuple(pillars),
                      floor_m=0.0, ceiling_m=self.ceiling / 100.0)
        return plain.transformed(0.0, 0.0, yaw_rad)


def _m(v: float) -> float:
    return v / 100.0


def _wall(ident: str, a: Point, b: Point, bottom: float, top: float, mat: str = "matte") -> Wall:
    return Wall(ident, (_m(a[0]), _m(a[1])), (_m(b[0]), _m(b[1])), _m(bottom), _m(top),
                Material.parse(mat))


def _finished(b: Building, ident: str, a: Point, e: Point, finish: str) -> list[Wall]:
    """A wall from a to e as its finish says: plain, dark, glass, or a window (a glass pane
    between a sill at 0.9 m and a lintel at 2.1 m across its middle third)."""
    top = b.ceiling
    if finish in ("plain", "dark", "glass"):
        return [_wall(ident, a, e, 0, top, {"plain": "matte"}.get(finish, finish))]
    p = (a[0] + (e[0] - a[0]) / 3, a[1] + (e[1] - a[1]) / 3)
    q = (a[0] + 2 * (e[0] - a[0]) / 3, a[1] + 2 * (e[1] - a[1]) / 3)
    return [_wall(f"{ident}_a", a, p, 0, top), _wall(f"{ident}_sill", p, q, 0, 90),
            _wall(f"{ident}_pane", p, q, 90, 210, "glass"), _wall(f"{ident}_lintel", p, q, 210, top),
            _wall(f"{ident}_b", q, e, 0, top)]


def _room_walls(b: Building, i: int, r: Room) -> list[Wall]:
    s, top, n = r.spec, b.ceiling, f"room{i}"
    out = _finished(b, f"{n}_south", (r.x0 + r.k("sw"), r.y0), (r.x1 - r.k("se"), r.y0), s.finish_s)
    out += _finished(b, f"{n}_north", (r.x0 + r.k("nw"), r.y1), (r.x1 - r.k("ne"), r.y1), s.finish_n)
    if i == 0:
        out.append(_wall(f"{n}_west", (r.x0, r.y0 + r.k("sw")), (r.x0, r.y1 - r.k("nw")), 0, top))
    if i == len(b.rooms) - 1:
        out.append(_wall(f"{n}_east", (r.x1, r.y0 + r.k("se")), (r.x1, r.y1 - r.k("ne")), 0, top))
    ends = {"sw": ((r.x0 + r.k("sw"), r.y0), (r.x0, r.y0 + r.k("sw"))),
            "se": ((r.x1 - r.k("se"), r.y0), (r.x1, r.y0 + r.k("se"))),
            "nw": ((r.x0 + r.k("nw"), r.y1), (r.x0, r.y1 - r.k("nw"))),
            "ne": ((r.x1 - r.k("ne"), r.y1), (r.x1, r.y1 - r.k("ne")))}
    out += [_wall(f"{n}_chamfer_{c}", *ends[c], 0, top) for c, k in r.chamfer if k > 0]
    return out


def _door_wall(b: Building, i: int, x: float, y: float, w: float, top: int) -> list[Wall]:
    """The wall shared by rooms i and i+1 with its doorway (and the lintel over it)."""
    r0, r1 = b.rooms[i], b.rooms[i + 1]
    lo, hi = min(r0.y0, r1.y0), max(r0.y1, r1.y1)
    n, ceiling = f"door{i}", b.ceiling
    out = [_wall(f"{n}_lintel", (x, y - w / 2), (x, y + w / 2), top, ceiling)]
    if y - w / 2 - lo >= 1:  # the doorway may take the whole wall beside a narrow room
        out.append(_wall(f"{n}_below", (x, lo), (x, y - w / 2), 0, ceiling))
    if hi - (y + w / 2) >= 1:
        out.append(_wall(f"{n}_above", (x, y + w / 2), (x, hi), 0, ceiling))
    return out


def _strip(b: Building, i: int, r: Room, side: str) -> tuple[list[Box], list[Pillar], list[Wall]]:
    """The furniture of one strip, laid along the wall until the strip's usable length ends."""
    s = r.spec
    depth, items = (s.strip_s, s.items_s) if side == "s" else (s.strip_n, s.items_n)
    boxes: list[Box] = []
    pillars: list[Pillar] = []
    walls: list[Wall] = []
    if depth <= 0:
        return boxes, pillars, walls
    wall_y, inward = (r.y0, 1.0) if side == "s" else (r.y1, -1.0)
    x, end = r.x0 + r.k(f"{side}w") + 30, r.x1 - r.k(f"{side}e") - 30
    for j, it in enumerate(items):
        n = f"room{i}_{side}{j}_{it.kind}"
        x += it.gap
        if it.kind in ("screen", "diagonal"):
            rise = depth - 10
            run = rise / math.tan(math.radians(it.angle))
            if x + run > end:
                break
            a = (x, wall_y + inward * 5)
            e = (x + run, wall_y + inward * (5 + rise))
            walls.append(_wall(n, a, e, 0, it.top, it.material))
            x += run
            continue
        if x + it.length > end:
            break
        if it.kind == "pillar":
            rad = min(depth // 2, it.length // 2, 30)
            cx, cy = x + rad, wall_y + inward * (depth - rad)
            pillars.append(Pillar(n, (_m(cx), _m(cy)), _m(rad), 0.0, b.ceiling / 100.0,
                                  Material.parse(it.material)))
            x += 2 * rad
            continue
        cy = wall_y + inward * depth / 2
        boxes.append(Box(n, (_m(x + it.length / 2), _m(cy)), (_m(it.length), _m(depth)), 0.0,
                         0.0, _m(it.top), Material.parse(it.material)))
        x += it.length
    return boxes, pillars, walls


def _tables(b: Building, i: int, r: Room) -> list[Box]:
    """The low furniture of a room; a table that would stand within the clearance of the take-off
    or landing spot is left out."""
    s = r.spec
    out = []
    y_lo, y_hi = r.y0 + s.strip_s, r.y1 - s.strip_n
    spots = [b.start] if i == 0 else []
    if i == len(b.rooms) - 1:
        spots.append(b.waypoints[-1])
    for j, t in enumerate(s.tables):
        if t.length > r.x1 - r.x0 or t.width > y_hi - y_lo:
            continue
        cx = r.x0 + t.length / 2 + (r.x1 - r.x0 - t.length) * t.u / 100
        cy = y_lo + t.width / 2 + (y_hi - y_lo - t.width) * t.v / 100
        near = any(max(abs(p[0] - cx) - t.length / 2, 0) ** 2 + max(abs(p[1] - cy) - t.width / 2, 0) ** 2
                   < b.clearance ** 2 for p in spots)
        if near:
            continue
        bottom = t.top - 4 if t.slab else 0
        out.append(Box(f"room{i}_table{j}", (_m(cx), _m(cy)), (_m(t.length), _m(t.width)), 0.0,
                       _m(bottom), _m(t.top)))
    return out


def layout(specs: list[RoomSpec], doors: list[DoorSpec], chamfers: dict[str, int], c: int,
           ceiling: int, start: tuple[int, int, int], landing: tuple[int, int, int]) -> Building:
    """Place the rooms in a chain, each against the doorway of the one before, and thread the
    mission through them: start, the interior points of each room, across each doorway, landing.
    `chamfers` cuts the outer corners of the end rooms (keys sw, nw of the first, se, ne of the
    last)."""
    rooms: list[Room] = []
    door_out: list[tuple[float, float, float, int]] = []
    x0, y0 = 0, 0
    for i, s in enumerate(specs):
        depth = 2 * c + s.strip_s + s.strip_n + s.free_y
        if i > 0:  # sit this room so that the doorway lies in its inner range
            d = doors[i - 1]
            _x, dy, _w, _t = door_out[-1]
            lo, hi = dy - depth + s.strip_n + c, dy - s.strip_s - c
            y0 = lo + (hi - lo) * d.offset // 100
        cut = tuple((k, v) for k, v in chamfers.items()
                    if v > 0 and ((i == 0 and k[1] == "w") or (i == len(specs) - 1 and k[1] == "e")))
        room = Room(x0, x0 + 2 * c + s.length, y0, y0 + depth, s, cut)
        rooms.append(room)
        if i < len(specs) - 1:
            d = doors[i]
            lo, hi = room.y0 + s.strip_s + c, room.y1 - s.strip_n - c
            dy = lo + (hi - lo) * d.at // 100
            door_out.append((room.x1, dy, 0.0, d.top))
        x0 = room.x1
    # widths, once both rooms beside each doorway are placed
    for i, (x, dy, _w, top) in enumerate(door_out):
        lo, hi = min(rooms[i].y0, rooms[i + 1].y0), max(rooms[i].y1, rooms[i + 1].y1)
        room_for = 2 * min(dy - lo, hi - dy) - 2 * c
        extra = min(80, room_for) * doors[i].extra // 100
        door_out[i] = (x, dy, 2 * c + extra, top)
    inner = [r.inner(c + 1) for r in rooms]
    start_pt = nearest_cm(fan_point(inner[0], start))
    pts: list[tuple[Point, bool]] = []  # (point, may be left out)
    for i, r in enumerate(rooms):
        pts += [(nearest_cm(fan_point(inner[i], smp)), True) for smp in r.spec.interior]
        if i < len(rooms) - 1:
            x, dy, _w, _t = door_out[i]
            pts += [((x - c, dy), False), ((x + c, dy), False)]
    pts.append((nearest_cm(fan_point(inner[-1], landing)), False))
    return Building(tuple(rooms), tuple(door_out), c, ceiling, start_pt, tuple(_thin(start_pt, pts)))


def _thin(start: Point, pts: list[tuple[Point, bool]], min_cm: float = 10.0) -> list[Point]:
    """The points less the interior ones within `min_cm` of a neighbour (legs of no length).
    Doorway points and the landing spot always stay: leaving one out would bend a leg across a
    doorway or a room."""
    out: list[tuple[Point, bool]] = []
    prev = start
    for k, (p, optional) in enumerate(pts):
        nxt = pts[k + 1][0] if k + 1 < len(pts) else None
        if optional and (math.dist(p, prev) < min_cm or (nxt is not None and math.dist(p, nxt) < min_cm)):
            continue
        out.append((p, optional))
        prev = p
    return [p for p, _ in out]

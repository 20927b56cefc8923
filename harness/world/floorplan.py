"""The hand-written floor-plan TOML format, read into a `World` with strict validation.

```toml
name = "office"
floor_m = 0.0                # floor height (default 0)
ceiling_m = 2.8              # ceiling height (default 3)
floor_material = "matte"     # matte | dark | glass
ceiling_material = "matte"
dark_max_range_m = 4.0       # a dark surface farther than this gives a weak return
ros_map = "scan.yaml"        # optional: walls from a ROS map_server map (relative to this
                             # file), extruded floor to ceiling, before the walls below

[[wall]]                     # a segment or a polyline of vertical rectangles
name = "outer"
points = [[0, 0], [20, 0], [20, 10], [0, 10]]
closed = true                # join the last point to the first
bottom_m = 0.0               # default: the floor
top_m = 2.8                  # default: the ceiling
material = "matte"
# gaps: a doorway reaches the floor, a window lies between a sill and a lintel.
# at_m is measured along the polyline from its first point to the gap's start.
openings = [ { at_m = 3.0, width_m = 0.9, top_m = 2.0 },
             { at_m = 8.0, width_m = 1.2, bottom_m = 0.9, top_m = 2.1 } ]

[[box]]                      # tables, chairs, sills, shelves
name = "table"
center = [4.0, 3.0]
size = [1.6, 0.8]            # along the box's own x and y
yaw_deg = 0.0
bottom_m = 0.70
top_m = 0.75

[[pillar]]
name = "column"
center = [10.0, 5.0]
radius_m = 0.25              # bottom_m/top_m default to floor/ceiling
```
"""

from __future__ import annotations

import math
from pathlib import Path

from harness.world.model import MATERIAL_NAMES, Box, Material, Pillar, Wall, World, WorldError
from harness.world.tomlread import Table, load_toml


def load_world(path: str | Path) -> World:
    """Read and validate the floor plan at `path`; raises `WorldError`."""
    return parse_world(load_toml(path, WorldError), source=str(path))


def parse_world(top: Table, source: str = "<memory>") -> World:
    """Build a `World` from the top-level table of a floor-plan file."""
    name = top.string("name", Path(source).stem)
    top.string("description", "")
    floor = top.number("floor_m", 0.0)
    ceiling = top.number("ceiling_m", 3.0)
    if ceiling <= floor:
        raise top.fail("ceiling_m", f"found {ceiling:g}, expected above floor_m ({floor:g})")
    floor_mat = _material(top, "floor_material")
    ceiling_mat = _material(top, "ceiling_material")
    dark = top.number("dark_max_range_m", 4.0, positive=True)

    walls: list[Wall] = []
    ros_map = top.string("ros_map", None)
    if ros_map is not None:
        from harness.mapimport import load_ros_map

        map_path = Path(source).parent / ros_map
        if not map_path.exists():
            raise top.fail("ros_map", f"{map_path} does not exist; expected a map_server YAML")
        walls.extend(load_ros_map(map_path, floor, ceiling).walls)
    for i, t in enumerate(top.tables("wall")):
        walls.extend(_walls(t, i, floor, ceiling))
    boxes = [_box(t, i, floor, ceiling) for i, t in enumerate(top.tables("box"))]
    pillars = [_pillar(t, i, floor, ceiling) for i, t in enumerate(top.tables("pillar"))]
    top.done()
    ids = [x.id for x in (*walls, *boxes, *pillars)]
    dup = sorted({x for x in ids if ids.count(x) > 1})
    if dup:
        raise top.fail(None, f"duplicate name {dup[0]!r}; expected names unique across walls, "
                       "boxes and pillars")
    return World(name=name, walls=tuple(walls), boxes=tuple(boxes), pillars=tuple(pillars),
                 floor_m=floor, ceiling_m=ceiling, floor_material=floor_mat,
                 ceiling_material=ceiling_mat, dark_max_range_m=dark, source=source)


def _material(t: Table, key: str = "material") -> Material:
    return Material.parse(t.string(key, "matte", MATERIAL_NAMES))


def _z_range(t: Table, floor: float, ceiling: float) -> tuple[float, float]:
    bottom = t.number("bottom_m", floor)
    top = t.number("top_m", ceiling)
    if not bottom < top:
        raise t.fail("bottom_m", f"found bottom_m {bottom:g} >= top_m {top:g}, "
                     "expected bottom below top")
    return bottom, top


def _point(t: Table, key: str, i: int, p: object) -> tuple[float, float]:
    ok = isinstance(p, list) and len(p) == 2 and all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in p)
    if not ok:
        raise t.fail(f"{key}[{i}]", f"found {p!r}, expected a point [x, y]")
    return (float(p[0]), float(p[1]))


def _walls(t: Table, index: int, floor: float, ceiling: float) -> list[Wall]:
    name = t.string("name", f"wall{index}")
    raw = t.get("points", list, expected="a list of at least 2 points [x, y]")
    pts = [_point(t, "points", i, p) for i, p in enumerate(raw)]
    if len(pts) < 2:
        raise t.fail("points", f"found {len(pts)} point(s), expected at least 2")
    if t.boolean("closed", False):
        if len(pts) < 3:
            raise t.fail("closed", "a closed wall needs at least 3 points")
        pts.append(pts[0])
    for i in range(len(pts) - 1):
        if math.dist(pts[i], pts[i + 1]) < 1e-6:
            raise t.fail(f"points[{i + 1}]", "repeats the previous point; expected a new point")
    bottom, top = _z_range(t, floor, ceiling)
    mat = _material(t)
    # pieces: (segment index, s0, s1, bottom, top) with s along the segment in metres
    lengths = [math.dist(pts[i], pts[i + 1]) for i in range(len(pts) - 1)]
    pieces: dict[int, list[tuple[float, float, float, float]]] = {
        i: [(0.0, lengths[i], bottom, top)] for i in range(len(lengths))}
    for k, o in enumerate(t.tables("openings")):
        _cut(o, k, pieces, lengths, bottom, top)
    t.done()
    out = []
    for i, segs in pieces.items():
        a, b = pts[i], pts[i + 1]
        for j, (s0, s1, zb, zt) in enumerate(sorted(segs)):
            f0, f1 = s0 / lengths[i], s1 / lengths[i]
            p0 = (a[0] + f0 * (b[0] - a[0]), a[1] + f0 * (b[1] - a[1]))
            p1 = (a[0] + f1 * (b[0] - a[0]), a[1] + f1 * (b[1] - a[1]))
            suffix = f"{i}" if len(segs) == 1 else f"{i}.{j}"
            ident = name if len(pieces) == 1 and len(segs) == 1 else f"{name}#{suffix}"
            out.append(Wall(ident, p0, p1, zb, zt, mat))
    return out


def _cut(o: Table, k: int, pieces: dict[int, list[tuple[float, float, float, float]]],
         lengths: list[float], bottom: float, top: float) -> None:
    at = o.number("at_m", min_value=0.0)
    width = o.number("width_m", positive=True)
    gap_lo = o.number("bottom_m", bottom)
    gap_hi = o.number("top_m", top)
    o.done()
    if not gap_lo < gap_hi:
        raise o.fail("bottom_m", f"found bottom_m {gap_lo:g} >= top_m {gap_hi:g}, "
                     "expected the gap's bottom below its top")
    start = 0.0
    for i, length in enumerate(lengths):
        if at < start + length - 1e-9:
            s0, s1 = at - start, at - start + width
            if s1 > length + 1e-9:
                raise o.fail("width_m", f"the opening ends {s1 - length:.3f} m past the corner "
                             f"of segment {i}; expected it within one segment")
            new = []
            for p0, p1, zb, zt in pieces[i]:
                if p1 <= s0 or p0 >= s1:
                    new.append((p0, p1, zb, zt))
                    continue
                if p0 < s0:
                    new.append((p0, s0, zb, zt))
                if p1 > s1:
                    new.append((s1, p1, zb, zt))
                if zb < gap_lo:
                    new.append((max(p0, s0), min(p1, s1), zb, min(zt, gap_lo)))
                if zt > gap_hi:
                    new.append((max(p0, s0), min(p1, s1), max(zb, gap_hi), zt))
            pieces[i] = [p for p in new if p[1] - p[0] > 1e-9 and p[3] - p[2] > 1e-9]
            return
        start += length
    raise o.fail("at_m", f"found {at:g}, expected less than the wall's length {start:g}")


def _box(t: Table, index: int, floor: float, ceiling: float) -> Box:
    name = t.string("name", f"box{index}")
    center = t.vector("center", 2)
    size = t.vector("size", 2)
    if min(size) <= 0:
        raise t.fail("size", f"found {list(size)}, expected two lengths > 0")
    yaw = math.radians(t.number("yaw_deg", 0.0))
    bottom, top = _z_range(t, floor, ceiling)
    mat = _material(t)
    t.done()
    return Box(name, (center[0], center[1]), (size[0], size[1]), yaw, bottom, top, mat)


def _pillar(t: Table, index: int, floor: float, ceiling: float) -> Pillar:
    name = t.string("name", f"pillar{index}")
    center = t.vector("center", 2)
    radius = t.number("radius_m", positive=True)
    bottom, top = _z_range(t, floor, ceiling)
    mat = _material(t)
    t.done()
    return Pillar(name, (center[0], center[1]), radius, bottom, top, mat)

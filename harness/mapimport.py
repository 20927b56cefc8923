"""Import of ROS map_server maps (YAML + PGM occupancy grid) as a `World`.

Occupied cells become walls extruded from floor to ceiling. Rather than one wall per cell, the
walls are the boundary between occupied and free cells: every cell edge with an occupied cell on
one side and a free one on the other, merged along each grid line into maximal runs. A room with
one-cell-thick walls becomes eight segments, and a building map stays a few hundred walls.

The YAML is map_server's flat format (`image`, `resolution`, `origin`, `negate`,
`occupied_thresh`, `free_thresh`, optional `mode`); it is read here without a YAML library.
Unknown cells (between the thresholds) count as free unless `unknown_is_wall`.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np

from harness.world.model import Material, Wall, World, WorldError


class MapImportError(WorldError):
    """A map_server map that cannot be read, with the file and what was expected."""


def read_map_yaml(path: str | Path) -> dict[str, object]:
    """The flat `key: value` pairs of a map_server YAML file."""
    path = Path(path)
    out: dict[str, object] = {}
    for lineno, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if ":" not in line:
            raise MapImportError(f"{path}:{lineno}: found {raw!r}, expected 'key: value'")
        key, value = (s.strip() for s in line.split(":", 1))
        out[key] = _scalar(value)
    return out


def _scalar(text: str) -> object:
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text.strip("'\"")


def read_pgm(path: str | Path) -> np.ndarray:
    """The pixels of a binary (P5) or ASCII (P2) PGM image, row 0 at the top."""
    path = Path(path)
    data = path.read_bytes()
    tokens: list[bytes] = []
    pos = 0
    while len(tokens) < 4:
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while end < len(data) and not data[end:end + 1].isspace():
            end += 1
        if end == pos:
            raise MapImportError(f"{path}: truncated PGM header")
        tokens.append(data[pos:end])
        pos = end
    magic, w, h, maxval = tokens[0], int(tokens[1]), int(tokens[2]), int(tokens[3])
    if magic == b"P5":
        dtype = np.uint8 if maxval < 256 else np.dtype(">u2")
        body = data[pos + 1:]
        n = w * h * np.dtype(dtype).itemsize
        if len(body) < n:
            raise MapImportError(f"{path}: found {len(body)} bytes of pixels, expected {n}")
        img = np.frombuffer(body[:n], dtype=dtype).reshape(h, w)
    elif magic == b"P2":
        img = np.array(data[pos:].split()[: w * h], dtype=int).reshape(h, w)
    else:
        raise MapImportError(f"{path}: found magic {magic!r}, expected a P5 or P2 PGM")
    return img.astype(float) / maxval


def occupancy_from_image(pixels: np.ndarray, negate: bool, occupied_thresh: float,
                         free_thresh: float, unknown_is_wall: bool = False) -> np.ndarray:
    """Occupied cells (bool, row 0 at the top) from map_server's trinary rule."""
    p = pixels if negate else 1.0 - pixels  # probability of occupancy
    occupied = p > occupied_thresh
    if unknown_is_wall:
        occupied |= ~(p < free_thresh)
    return occupied


def walls_from_grid(occupied: np.ndarray, resolution: float, origin_x: float, origin_y: float,
                    floor_m: float, ceiling_m: float, name: str = "map") -> list[Wall]:
    """Merged boundary segments of the occupied cells (row 0 at the top, as in the image)."""
    occ = np.flipud(np.asarray(occupied, dtype=bool))  # row 0 at the bottom: y grows with row
    h, w = occ.shape
    pad = np.zeros((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = occ
    walls: list[Wall] = []

    def runs(mask: np.ndarray) -> list[tuple[int, int]]:
        edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
        return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))

    # horizontal edges: grid line y = r lies between rows r - 1 and r
    horiz = pad[:-1, 1:-1] != pad[1:, 1:-1]  # (h + 1, w)
    for r in range(h + 1):
        y = origin_y + r * resolution
        for c0, c1 in runs(horiz[r]):
            walls.append(Wall(f"{name}/h{len(walls)}", (origin_x + c0 * resolution, y),
                              (origin_x + c1 * resolution, y), floor_m, ceiling_m))
    vert = pad[1:-1, :-1] != pad[1:-1, 1:]  # (h, w + 1)
    for c in range(w + 1):
        x = origin_x + c * resolution
        for r0, r1 in runs(vert[:, c]):
            walls.append(Wall(f"{name}/v{len(walls)}", (x, origin_y + r0 * resolution),
                              (x, origin_y + r1 * resolution), floor_m, ceiling_m))
    return walls


def load_ros_map(yaml_path: str | Path, floor_m: float = 0.0, ceiling_m: float = 2.8,
                 unknown_is_wall: bool = False) -> World:
    """A `World` from a map_server YAML file and the image it names (P5/P2 PGM)."""
    yaml_path = Path(yaml_path)
    meta = read_map_yaml(yaml_path)
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise MapImportError(f"{yaml_path}: {key}: missing; expected map_server's {key}")
    res = meta["resolution"]
    if not isinstance(res, int | float) or res <= 0:
        raise MapImportError(f"{yaml_path}: resolution: found {res!r}, expected metres > 0")
    origin = meta["origin"]
    if not (isinstance(origin, list | tuple) and len(origin) == 3):
        raise MapImportError(f"{yaml_path}: origin: found {origin!r}, expected [x, y, yaw]")
    if abs(float(origin[2])) > 1e-9:
        raise MapImportError(f"{yaml_path}: origin: found yaw {origin[2]!r}, expected 0 "
                             "(rotated maps are not supported)")
    mode = meta.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise MapImportError(f"{yaml_path}: mode: found {mode!r}, expected trinary/scale/raw")
    image = yaml_path.parent / str(meta["image"])
    if not image.exists():
        raise MapImportError(f"{yaml_path}: image: {image} does not exist")
    pixels = read_pgm(image)
    occ = occupancy_from_image(pixels, bool(meta.get("negate", 0)),
                               float(meta.get("occupied_thresh", 0.65)),
                               float(meta.get("free_thresh", 0.196)), unknown_is_wall)
    walls = walls_from_grid(occ, float(res), float(origin[0]), float(origin[1]), floor_m,
                            ceiling_m, yaml_path.stem)
    if not math.isfinite(ceiling_m) or ceiling_m <= floor_m:
        raise MapImportError(f"{yaml_path}: ceiling {ceiling_m} must lie above floor {floor_m}")
    return World(name=yaml_path.stem, walls=tuple(walls), floor_m=floor_m, ceiling_m=ceiling_m,
                 floor_material=Material.MATTE, source=str(yaml_path))

"""Floor-plan pictures (matplotlib, Agg): walls by material, boxes, pillars, paths, scan points.

`python -m harness.render fixtures/scenarios/X.toml out.png` draws a scenario's world with its
start pose and mission path.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrow, Polygon

from harness.world.model import Material, World

WALL_COLOURS = {Material.MATTE: "#222222", Material.DARK: "#7b3fa0", Material.GLASS: "#3fa7d6"}


def render_world(world: World, path_png: str | Path,
                 paths: Mapping[str, np.ndarray] | Sequence[np.ndarray] | None = None,
                 scan_points: np.ndarray | None = None, title: str | None = None,
                 start: tuple[float, float, float] | None = None) -> Path:
    """Draw `world` to scale into `path_png`.

    `paths`: named (or unnamed) (N, >=2) arrays of world x, y; `scan_points`: (M, >=2) world
    points; `start`: (x, y, yaw_rad) drawn as an arrow. Returns the file written.
    """
    # A Figure on its own Agg canvas, not pyplot: no global figure state, and pyplot's import
    # (about a second) is never paid.
    fig = Figure(figsize=(9, 7), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    _draw(ax, world, paths, scan_points, start)
    ax.set_title(title or world.name)
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.grid(True, lw=0.3, alpha=0.5)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=7)
    path_png = Path(path_png)
    path_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path_png, bbox_inches="tight")
    return path_png


def _draw(ax: Axes, world: World, paths: Mapping[str, np.ndarray] | Sequence[np.ndarray] | None,
          scan_points: np.ndarray | None, start: tuple[float, float, float] | None) -> None:
    seen: set[str] = set()
    for w in world.walls:
        # a piece below a window or above a door or window: drawn thin and dashed, so the
        # openings show in plan
        low = w.top_m < world.ceiling_m - 0.3 or w.bottom_m > world.floor_m + 0.3
        label = w.material.name.lower() + (" (partial height)" if low else "")
        ax.plot([w.p0[0], w.p1[0]], [w.p0[1], w.p1[1]], color=WALL_COLOURS[w.material],
                lw=1.0 if low else 2.0, ls="--" if low else "-", solid_capstyle="butt",
                label=None if label in seen else label)
        seen.add(label)
    for b in world.boxes:
        ax.add_patch(Polygon(b.corners(), closed=True, fc="#d9a441", ec="#7a5a12", alpha=0.6,
                             lw=0.8, label=None if "box" in seen else "box"))
        seen.add("box")
    for p in world.pillars:
        ax.add_patch(Circle(p.center, p.radius_m, fc="#999999", ec="#333333",
                            label=None if "pillar" in seen else "pillar"))
        seen.add("pillar")
    if scan_points is not None and len(scan_points):
        pts = np.asarray(scan_points)
        ax.plot(pts[:, 0], pts[:, 1], ".", ms=1.0, color="#c0392b", label="scan points")
    items = paths.items() if isinstance(paths, Mapping) else enumerate(paths or ())
    for name, xy in items:
        xy = np.asarray(xy)
        ax.plot(xy[:, 0], xy[:, 1], lw=1.2, label=str(name))
    if start is not None:
        x, y, yaw = start
        ax.add_patch(FancyArrow(x, y, 0.6 * math.cos(yaw), 0.6 * math.sin(yaw), width=0.08,
                                color="#1e8449", label="start"))
    xmin, ymin, xmax, ymax = world.bounds()
    if xmax > xmin and ymax > ymin:
        m = 0.05 * max(xmax - xmin, ymax - ymin) + 0.5
        ax.set_xlim(xmin - m, xmax + m)
        ax.set_ylim(ymin - m, ymax + m)


def render_scenario(scenario_path: str | Path, path_png: str | Path) -> Path:
    """Draw a scenario's world, start pose and mission path."""
    from harness.scenario import load_scenario

    s = load_scenario(scenario_path)
    path = [(s.start.x, s.start.y)] + [(w.x, w.y) for w in s.mission.waypoints]
    title = f"{s.name}: {s.world.name}, mission {s.mission.path_length_m(s.start):.1f} m"
    return render_world(s.world, path_png, paths={"mission": np.array(path)}, title=title,
                        start=(s.start.x, s.start.y, math.radians(s.start.yaw_deg)))


def main(argv: list[str] | None = None) -> int:
    """Command line: render a scenario (or a world file) to a PNG."""
    ap = argparse.ArgumentParser(prog="python -m harness.render", description=__doc__)
    ap.add_argument("file", help="a scenario TOML (or a world TOML / ROS map YAML)")
    ap.add_argument("out", help="the PNG to write")
    args = ap.parse_args(argv)
    try:
        src = Path(args.file)
        if src.suffix in (".yaml", ".yml"):
            from harness.mapimport import load_ros_map

            out = render_world(load_ros_map(src), args.out)
        elif src.parent.name == "worlds":
            from harness.world.floorplan import load_world

            out = render_world(load_world(src), args.out)
        else:
            out = render_scenario(src, args.out)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

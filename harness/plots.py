"""The run's picture, like the paper's figures 4-7: floor plan, true path, estimated path, and the
map reconstructed from the horizontal scans placed at the estimated poses."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from harness.judge import Evidence
from harness.render import render_world
from harness.scenario import Scenario


def write_run_png(sc: Scenario, ev: Evidence, scan_points_map: np.ndarray | None, path: Path) -> Path:
    """`scan_points_map`: reconstructed map points in the navigator's map frame (M, 2 or 3)."""
    frame = sc.map_frame
    paths: dict[str, np.ndarray] = {}
    if len(ev.truth):
        paths["true path"] = frame.map_to_world(ev.truth.xyz)[:, :2]
    if len(ev.estimate):
        paths["estimated path"] = frame.map_to_world(ev.estimate.xyz)[:, :2]
    pts = None
    if scan_points_map is not None and len(scan_points_map):
        p = np.zeros((len(scan_points_map), 3))
        p[:, :2] = np.asarray(scan_points_map)[:, :2]
        pts = frame.map_to_world(p)[:, :2]
    s = sc.start
    return render_world(
        sc.world, path, paths=paths, scan_points=pts, title=f"{sc.name}: truth, estimate, map from estimate",
        start=(s.x, s.y, math.radians(s.yaw_deg)),
    )

"""The scenario's mission in the navigator's map frame: the path the judge follows, and the
mission file the navigator is handed (docs/CONTRACT.md)."""

from __future__ import annotations

import math

import numpy as np

from harness.scenario import Scenario


def mission_path_map(scenario: Scenario) -> np.ndarray:
    """The mission as the judge follows it, in the map frame: the start on the floor, the
    take-off point above it, then each waypoint; shape (M, 3)."""
    frame = scenario.map_frame
    m = scenario.mission
    wps = [frame.world_to_map(np.array([w.x, w.y, w.z])) for w in m.waypoints]
    return np.vstack([[0.0, 0.0, 0.0], [0.0, 0.0, m.takeoff_height_m], *wps])


def waypoint_yaws_map(scenario: Scenario) -> np.ndarray:
    """The yaw each waypoint commands, in the map frame (radians), one per waypoint."""
    frame = scenario.map_frame
    return np.array([frame.yaw_world_to_map(math.radians(w.yaw_deg))
                     for w in scenario.mission.waypoints], dtype=float)


def mission_to_map_toml(scenario: Scenario) -> str:
    """The CONTRACT.md mission file for `scenario`, waypoints converted into the map frame."""
    frame = scenario.map_frame
    m = scenario.mission
    lines = [
        f"# mission for scenario {scenario.name!r}, map frame (CONTRACT.md)",
        f"# map origin at world ({frame.x0:g}, {frame.y0:g}, {frame.z0:g}), "
        f"x axis at world yaw {math.degrees(frame.yaw_rad):g} deg",
        f"takeoff_height_m = {_num(m.takeoff_height_m)}",
        f"climb_speed_mps = {_num(m.climb_speed_mps)}",
        f"land_speed_mps = {_num(m.land_speed_mps)}",
    ]
    for wp in m.waypoints:
        x, y, z = frame.world_to_map(np.array([wp.x, wp.y, wp.z]))
        yaw = math.degrees(frame.yaw_world_to_map(math.radians(wp.yaw_deg)))
        lines += ["", "[[waypoint]]", f"x = {_num(x)}", f"y = {_num(y)}", f"z = {_num(z)}",
                  f"yaw_deg = {_num(yaw)}", f"speed_mps = {_num(wp.speed_mps)}",
                  f"hold_s = {_num(wp.hold_s)}"]
    return "\n".join(lines) + "\n"


def _num(v: float) -> str:
    v = round(float(v), 6)
    if v == 0:
        v = 0.0
    return repr(v)

"""World <-> map frame (CONTRACT.md) and the mission file written for the navigator."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from harness.frames import MOUNT_V, MapFrame, grid_yaw, rpy_matrices, wrap_pi
from harness.mission import mission_to_map_toml
from harness.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("yaw0, alpha, expected", [
    (0, 90, 0), (40, 90, 0), (50, 90, 90), (-50, 90, -90), (179, 90, 180),
    (30, 45, 45), (20, 45, 0), (100, 45, 90),
])
def test_grid_yaw(yaw0: float, alpha: float, expected: float) -> None:
    assert math.degrees(grid_yaw(math.radians(yaw0), alpha)) == pytest.approx(expected)


def test_rotation_order() -> None:
    # R = Rz Ry Rx: roll then pitch then yaw, body <- scanner
    r = rpy_matrices(np.float64(0), np.float64(math.pi / 2), np.float64(0))
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 0, -1], atol=1e-12)  # pitch up = nose down
    # CONTRACT.md's vertical mount: theta points along (sin theta, 0, -cos theta)
    rv = MOUNT_V.rotation()
    for th in (0.0, 0.5, -1.2):
        np.testing.assert_allclose(rv @ [math.cos(th), math.sin(th), 0],
                                   [math.sin(th), 0, -math.cos(th)], atol=1e-12)


@given(st.floats(-50, 50), st.floats(-50, 50), st.floats(-math.pi, math.pi),
       st.floats(-50, 50), st.floats(-50, 50))
def test_round_trip(x0: float, y0: float, yaw: float, x: float, y: float) -> None:
    f = MapFrame(x0, y0, 0.5, yaw)
    p = np.array([x, y, 1.0])
    np.testing.assert_allclose(f.map_to_world(f.world_to_map(p)), p, atol=1e-9)
    assert abs(wrap_pi(f.yaw_map_to_world(f.yaw_world_to_map(0.3)) - 0.3)) < 1e-9


def test_map_frame_axes() -> None:
    # start at (2, 3) heading 80 deg, alpha 90: map x points world north
    f = MapFrame.from_start(2.0, 3.0, 0.0, math.radians(80), 90)
    np.testing.assert_allclose(f.world_to_map([2.0, 5.0, 1.0]), [2.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(f.world_to_map([1.0, 3.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-12)
    assert math.degrees(f.yaw_world_to_map(math.radians(80))) == pytest.approx(-10)


def test_mission_file_for_office_loop() -> None:
    s = load_scenario(ROOT / "fixtures" / "scenarios" / "office_loop.toml")
    m = tomllib.loads(mission_to_map_toml(s))
    assert set(m) == {"takeoff_height_m", "climb_speed_mps", "land_speed_mps", "waypoint"}
    wp = m["waypoint"]
    assert len(wp) == len(s.mission.waypoints)
    assert set(wp[0]) == {"x", "y", "z", "yaw_deg", "speed_mps", "hold_s"}
    # the loop returns to the start: the last waypoint is the map origin
    assert (wp[-1]["x"], wp[-1]["y"]) == pytest.approx((0.0, 0.0))
    w0 = s.mission.waypoints[0]
    assert (wp[0]["x"], wp[0]["y"]) == pytest.approx((w0.x - s.start.x, w0.y - s.start.y))


def test_mission_file_turned_frame(tmp_path: Path) -> None:
    (tmp_path / "w.toml").write_text("[[wall]]\npoints = [[-9, -9], [9, -9], [9, 9], [-9, 9]]\n"
                                     "closed = true\n")
    (tmp_path / "s.toml").write_text(
        'world = "w.toml"\ntime_limit_s = 30\n[start]\nx = 1\ny = 1\nyaw_deg = 100\n'
        "[mission]\n[[mission.waypoint]]\nx = 1\ny = 4\nyaw_deg = 90\n"
        "[navigator]\nalpha_deg = 90\n")
    m = tomllib.loads(mission_to_map_toml(load_scenario(tmp_path / "s.toml")))
    w = m["waypoint"][0]
    # map x is world north (the grid direction nearest 100 deg): 3 m north is map (3, 0)
    assert (w["x"], w["y"], w["z"], w["yaw_deg"]) == pytest.approx((3.0, 0.0, 1.0, 0.0))


def _bits(values) -> list[int]:
    return np.asarray(values, dtype=float).view(np.int64).tolist()


@given(st.floats(-50, 50), st.floats(-50, 50), st.floats(-5, 5),
       st.one_of(st.floats(-20, 20), st.sampled_from([0.0, -0.0, math.pi, -math.pi, 3 * math.pi])),
       st.floats(-math.pi, math.pi))
def test_one_pose_to_the_map_on_floats_is_the_array_path_bit_for_bit(x, y, z, yaw, frame_yaw) -> None:
    # The truth sampler's float path must round exactly as world_to_map and yaw_world_to_map.
    frame = MapFrame(1.25, -3.5, 0.1, frame_yaw)
    m = frame.world_to_map(np.array([x, y, z]))
    want = [*m.tolist(), frame.yaw_world_to_map(yaw)]
    assert _bits(frame.pose_world_to_map(x, y, z, yaw)) == _bits(want)

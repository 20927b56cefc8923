"""Scenario files: defaults, derived values, and errors naming the file and the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.frames import MOUNT_H, MOUNT_V
from harness.scenario import ScenarioError, load_scenario

WORLD = """
ceiling_m = 2.8
[[wall]]
name = "room"
points = [[0, 0], [10, 0], [10, 8], [0, 8]]
closed = true
"""

MINIMAL = """
world = "world.toml"
time_limit_s = 60
[start]
x = 2.0
y = 2.0
[mission]
[[mission.waypoint]]
x = 6.0
y = 2.0
"""


def write(tmp_path: Path, text: str) -> Path:
    (tmp_path / "world.toml").write_text(WORLD)
    p = tmp_path / "scn.toml"
    p.write_text(text)
    return p


def test_minimal_defaults(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, MINIMAL))
    assert s.name == "scn"
    assert s.world.ceiling_m == 2.8 and s.world_path == (tmp_path / "world.toml").resolve()
    assert s.airframe.lidar_h == MOUNT_H and s.airframe.lidar_v == MOUNT_V
    assert s.devices.lidar_h.model == "UTM-30LX" and s.devices.lidar_h.rate_hz == 40.0
    assert s.devices.lidar_v.model == "URG-04LX" and s.devices.lidar_v.rate_hz == 10.0
    assert s.timing.mode == "lockstep" and s.navigator.alpha_deg == 90.0
    assert s.faults == () and s.spin is None and not s.estimate_only
    assert s.mission.waypoints[0].z == s.mission.takeoff_height_m == 1.0
    assert s.criteria.must_land and s.criteria.no_collision and s.criteria.ate_rmse_m is None


def test_full_sections(tmp_path: Path) -> None:
    text = MINIMAL + """
[devices.lidar_h]
skip = 3
[airframe]
collision_radius_m = 0.25
[airframe.lidar_v]
position = [0.1, 0.0, 0.05]
[timing]
mode = "accelerated"
speed = 4
[navigator]
alpha_deg = 45
translation = "lines"
[criteria]
ate_rmse_m = 0.1
max_stalls = 2
[[faults]]
kind = "drop_frames"
at_s = 10
device = "lidar_h"
count = 3
[[faults]]
kind = "usb_disconnect"
at_s = 20.5
[spin]
profile = [[0, 0], [5, 30], [10, -30]]
"""
    s = load_scenario(write(tmp_path, text))
    assert s.devices.lidar_h.rate_hz == 10.0
    assert s.airframe.collision_radius_m == 0.25
    assert s.airframe.lidar_v.position == (0.1, 0.0, 0.05)
    assert s.airframe.lidar_v.rpy_deg == MOUNT_V.rpy_deg
    assert (s.timing.mode, s.timing.speed) == ("accelerated", 4.0)
    assert (s.navigator.alpha_deg, s.navigator.translation) == (45.0, "lines")
    assert s.criteria.max_stalls == 2
    assert s.faults[0] == {"kind": "drop_frames", "at_s": 10, "device": "lidar_h", "count": 3}
    assert s.faults[1]["kind"] == "usb_disconnect"
    assert s.spin is not None
    assert [s.spin.rate_deg_s(t) for t in (1, 5, 7, 12)] == [0.0, 30.0, 30.0, -30.0]


@pytest.mark.parametrize("change, key, words", [
    (lambda t: t.replace('world = "world.toml"\n', ""), "world", "missing"),
    (lambda t: t.replace("[start]\nx = 2.0\n", "[start]\n"), "start.x", "missing"),
    (lambda t: t.replace("time_limit_s = 60", 'time_limit_s = "long"'), "time_limit_s",
     "expected a number"),
    (lambda t: t + "[timing]\nmode = 'fast'\n", "timing.mode", "realtime, accelerated, lockstep"),
    (lambda t: t + "colour = 1\n", "colour", "unknown key"),
    (lambda t: t + "[airframe]\nwingspan = 1\n", "airframe.wingspan", "unknown key"),
    (lambda t: t + "[devices.lidar_h]\nmodel = 'LMS100'\n", "devices.lidar_h.model",
     "UTM-30LX"),
    (lambda t: t + "[devices.lidar_h]\nskip = 12\n", "devices.lidar_h.skip", "0-9"),
    (lambda t: t + "[devices.lidar_v]\ntimer_start_ms = 16777216\n",
     "devices.lidar_v.timer_start_ms", "24-bit"),
    (lambda t: t + "[devices.lidar_h]\ntimer_start_ms = 1.5\n", "devices.lidar_h.timer_start_ms",
     "an integer"),
    (lambda t: t + "[[faults]]\nat_s = 3\n", "faults[0].kind", "missing"),
    (lambda t: t + "[[faults]]\nkind = 'stall'\n", "faults[0].at_s", "missing"),
    (lambda t: t + "[spin]\nprofile = [[0, 1], [0, 2]]\n", "spin.profile[1]", "increas"),
    (lambda t: t + "[airframe.lidar_h]\nposition = [0, 0]\n", "airframe.lidar_h.position",
     "3 numbers"),
    (lambda t: t + "[criteria]\nate_rmse_m = -1\n", "criteria.ate_rmse_m", "> 0"),
    (lambda t: t.replace("x = 2.0\ny = 2.0", "x = 0.1\ny = 2.0"), "start", "touches wall"),
    (lambda t: t.replace("[mission]\n[[mission.waypoint]]\nx = 6.0\ny = 2.0\n", "[mission]\n"),
     "mission.waypoint", "missing"),
    (lambda t: t.replace("world.toml", "other.toml"), "world", "no such file"),
])
def test_bad_scenario_names_file_and_key(tmp_path: Path, change, key: str, words: str) -> None:
    path = write(tmp_path, change(MINIMAL))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    msg = str(err.value)
    assert str(path) in msg and key in msg and words in msg


TURNING = MINIMAL.replace("[start]\nx = 2.0\ny = 2.0\n", "[start]\nx = 2.0\ny = 2.0\nyaw_deg = 30.0\n") + """
yaw_deg = 5.0
[[mission.waypoint]]
x = 6.0
y = 6.0
yaw_deg = 90.0
[[mission.waypoint]]
x = 2.0
y = 6.0
"""


def test_a_waypoint_without_yaw_keeps_the_heading_it_has(tmp_path: Path) -> None:
    no_yaw = load_scenario(write(tmp_path, MINIMAL.replace("y = 2.0\n[mission]", "y = 2.0\nyaw_deg = 30.0\n[mission]")))
    assert no_yaw.mission.waypoints[0].yaw_deg == 30.0  # the start's, not world yaw 0
    s = load_scenario(write(tmp_path, TURNING))
    assert [w.yaw_deg for w in s.mission.waypoints] == [5.0, 90.0, 90.0]


def test_a_scanner_clock_can_start_near_the_wrap(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, MINIMAL + "[devices.lidar_h]\ntimer_start_ms = 16757216\n"))
    assert s.devices.lidar_h.timer_start_ms == 16757216 and s.devices.lidar_v.timer_start_ms == 0


def test_bad_world_is_reported_through_the_scenario(tmp_path: Path) -> None:
    path = write(tmp_path, MINIMAL)
    (tmp_path / "world.toml").write_text("[[wall]]\npoints = [[0, 0]]\n")
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert "world.toml" in str(err.value) and "wall[0].points" in str(err.value)


def test_ros_map_world(tmp_path: Path) -> None:
    import numpy as np

    img = np.full((40, 40), 254, dtype=np.uint8)
    img[0, :] = img[-1, :] = img[:, 0] = img[:, -1] = 0
    (tmp_path / "m.pgm").write_bytes(b"P5\n40 40\n255\n" + img.tobytes())
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.2\norigin: [0.0, 0.0, 0.0]\n")
    p = write(tmp_path, MINIMAL.replace("world.toml", "m.yaml"))
    s = load_scenario(p)
    assert len(s.world.walls) == 8


def test_every_criterion_is_documented() -> None:
    from harness.criteria import TABLE

    doc = (Path(__file__).resolve().parents[2] / "docs" / "SCENARIOS.md").read_text()
    missing = [c.name for c in TABLE if f"| `{c.name}` |" not in doc]
    assert not missing, f"docs/SCENARIOS.md section 2 lacks {missing}"

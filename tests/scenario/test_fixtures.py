"""Every fixture scenario loads, validates, keeps its distances from walls and renders."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from harness.fuzz.draw import CRUISE_TOP_CM
from harness.mission import mission_to_map_toml
from harness.render import render_scenario
from harness.scenario import Scenario, load_scenario
from harness.world import clearance
from harness.world.collision import collision

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "fixtures" / "scenarios").glob("*.toml"))
EXPECTED = {"office_loop", "imav2014", "corridor", "hall45", "clutter", "tables", "spin"}
# Fixtures flown longer on purpose (judged for drift), and their flight time's limit (s).
LONG_FLIGHTS = {"long_loop": 240.0}
PATH_CLEARANCE_M = 0.6
START_CLEARANCE_M = 1.0
# Fixtures kept from `hil fuzz` (docs/FUZZ.md 6): drawn by the generator, whose missions keep
# its stated clearance from the start on (0.6 m) and may be short; the hand-drawn fixtures'
# start clearance and flight length do not apply to them.
GENERATED = {"small_room", "doorway45"}
GENERATED_MIN_FLIGHT_S = 3.0
GENERATED_MAX_Z_M = CRUISE_TOP_CM / 100.0  # the generator's highest waypoint


def test_all_fixtures_present() -> None:
    assert EXPECTED <= {p.stem for p in SCENARIOS}


def _flight_points(s: Scenario, step: float = 0.05) -> np.ndarray:
    """(x, y, z) samples along take-off, every leg and landing."""
    floor = s.world.floor_m
    pts = [(s.start.x, s.start.y, floor + z)
           for z in np.arange(0.0, s.mission.takeoff_height_m, step)]
    prev = np.array([s.start.x, s.start.y, floor + s.mission.takeoff_height_m])
    for w in s.mission.waypoints:
        nxt = np.array([w.x, w.y, w.z])
        n = max(2, int(np.linalg.norm(nxt - prev) / step))
        pts += [tuple(prev + f * (nxt - prev)) for f in np.linspace(0.0, 1.0, n)]
        prev = nxt
    return np.array(pts)


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_fixture_loads_and_keeps_clear(path: Path) -> None:
    s = load_scenario(path)
    h = s.airframe.collision_height_m
    d, what = clearance(s.world, s.start.x, s.start.y, s.world.floor_m,
                        s.world.floor_m + s.mission.takeoff_height_m + h)
    start_clearance = PATH_CLEARANCE_M if s.name in GENERATED else START_CLEARANCE_M
    assert d >= start_clearance, f"start is {d:.2f} m from {what}"
    worst = min((clearance(s.world, x, y, z, z + h) + (x, y, z) for x, y, z in _flight_points(s)),
                key=lambda r: r[0])
    assert worst[0] >= PATH_CLEARANCE_M, f"path at {worst[2:]} is {worst[0]:.2f} m from {worst[1]}"
    for x, y, z in _flight_points(s):
        assert collision(s.world, (x, y, z), s.airframe.collision_radius_m, h) is None
    top = GENERATED_MAX_Z_M if s.name in GENERATED else 1.2
    assert all(0.7 <= w.z <= top for w in s.mission.waypoints)


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_fixture_mission_is_modest(path: Path) -> None:
    s = load_scenario(path)
    flight_s = sum(w.hold_s for w in s.mission.waypoints)
    prev = (s.start.x, s.start.y)
    for w in s.mission.waypoints:
        flight_s += math.dist(prev, (w.x, w.y)) / w.speed_mps
        prev = (w.x, w.y)
    shortest = GENERATED_MIN_FLIGHT_S if s.name in GENERATED else 15.0
    assert shortest <= flight_s <= LONG_FLIGHTS.get(s.name, 90.0)
    assert s.time_limit_s >= flight_s + 20.0
    text = mission_to_map_toml(s)
    assert text.count("[[waypoint]]") == len(s.mission.waypoints)


def test_office_loop_is_about_60_m() -> None:
    s = load_scenario(ROOT / "fixtures" / "scenarios" / "office_loop.toml")
    assert 55.0 <= s.mission.path_length_m(s.start) <= 65.0
    assert s.navigator.alpha_deg == 90


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_fixture_renders(path: Path, tmp_path: Path) -> None:
    out = render_scenario(path, tmp_path / f"{path.stem}.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 10_000


WORLDS = sorted((ROOT / "fixtures" / "worlds").glob("*.toml"))


@pytest.mark.parametrize("path", WORLDS, ids=[p.stem for p in WORLDS])
def test_world_file_loads_and_renders(path: Path, tmp_path: Path) -> None:
    from harness.render import render_world
    from harness.world import load_world

    world = load_world(path)
    assert world.walls and world.name == path.stem
    assert render_world(world, tmp_path / "w.png").stat().st_size > 10_000


def test_render_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from harness.render import main

    out = tmp_path / "office.png"
    assert main([str(ROOT / "fixtures" / "scenarios" / "office_loop.toml"), str(out)]) == 0
    assert out.exists() and str(out) in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text("world = 3\n")
    assert main([str(bad), str(tmp_path / "x.png")]) == 2
    assert "bad.toml: world" in capsys.readouterr().err


def test_hall45_walls_lie_on_45_degree_grid() -> None:
    s = load_scenario(ROOT / "fixtures" / "scenarios" / "hall45.toml")
    assert s.navigator.alpha_deg == 45
    for w in s.world.walls:
        ang = math.degrees(math.atan2(w.p1[1] - w.p0[1], w.p1[0] - w.p0[0])) % 45.0
        assert min(ang, 45.0 - ang) < 0.05, w.id


def test_clutter_has_walls_off_the_grid_and_a_pillar() -> None:
    s = load_scenario(ROOT / "fixtures" / "scenarios" / "clutter.toml")
    off = [w for w in s.world.walls
           if min(math.degrees(math.atan2(w.p1[1] - w.p0[1], w.p1[0] - w.p0[0])) % 90.0,
                  90.0 - math.degrees(math.atan2(w.p1[1] - w.p0[1], w.p1[0] - w.p0[0])) % 90.0)
           > 5.0]
    assert len(off) >= 2 and s.world.pillars


def test_tables_flies_low_over_tables() -> None:
    s = load_scenario(ROOT / "fixtures" / "scenarios" / "tables.toml")
    assert all(0.8 <= w.z <= 1.0 for w in s.mission.waypoints)
    assert min(b.top_m for b in s.world.boxes) < 0.8


def test_spin_profile() -> None:
    s = load_scenario(ROOT / "fixtures" / "scenarios" / "spin.toml")
    assert s.estimate_only and s.spin is not None
    assert max(abs(r) for _, r in s.spin.profile) > 45.0

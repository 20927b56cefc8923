"""The generated flights: every mission keeps its stated clearance (checked by geometry, apart
from how the building was built), a draw written out reads back as the same scenario, and a seed
draws the same flights every time."""

from __future__ import annotations

import dataclasses
import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as hyp_seed

from harness.fuzz.clearance import nearest
from harness.fuzz.draw import CRITERIA, Draw
from harness.fuzz.strategy import flights, seeded_draws
from harness.scenario import load_scenario
from harness.world.model import Box, Wall

SETTINGS = settings(max_examples=100, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _read_back(d: Draw, where: Path):
    return load_scenario(d.write(where, "a test"))


@SETTINGS
@given(flights())
def test_every_mission_keeps_its_clearance_and_reads_back_unchanged(d):
    with tempfile.TemporaryDirectory() as td:
        sc = _read_back(d, Path(td))
    near = nearest(sc)
    assert near.distance_m >= d.clearance_m - 1e-9, near
    # the same things the generator made (the reader cuts walls in floating point: to 1e-12)
    assert [(w.id, w.bottom_m, w.top_m, w.material) for w in sc.world.walls] == \
        [(w.id, w.bottom_m, w.top_m, w.material) for w in d.world.walls]
    assert all(math.dist(a.p0, b.p0) < 1e-12 and math.dist(a.p1, b.p1) < 1e-12
               for a, b in zip(sc.world.walls, d.world.walls, strict=True))
    assert [b.id for b in sc.world.boxes] == [b.id for b in d.world.boxes]
    assert sc.world.pillars == d.world.pillars and sc.world.ceiling_m == d.world.ceiling_m
    assert sc.start == d.start and sc.mission == d.mission and sc.seed == d.seed
    assert sc.navigator.alpha_deg == d.alpha_deg and sc.devices.lidar_h.skip == d.skip
    assert sc.faults == ((dict(d.fault),) if d.fault else ())
    assert sc.criteria.must_complete and sc.criteria.ate_rmse_m == CRITERIA["ate_rmse_m"]
    assert sc.time_limit_s > sc.mission.path_length_m(sc.start) / sc.mission.waypoints[0].speed_mps


@SETTINGS
@given(flights(faults=False))
def test_walls_lie_on_the_alpha_grid_but_for_the_off_grid_screens(d):
    alpha = math.radians(d.alpha_deg)
    for w in d.world.walls:
        angle = math.atan2(w.p1[1] - w.p0[1], w.p1[0] - w.p0[0])
        off = abs(math.remainder(angle, alpha))
        assert off < 1e-9 or "_screen" in w.id, (w.id, math.degrees(angle))


def test_the_check_finds_a_wall_or_a_box_across_a_leg_but_not_one_under_it(tmp_path):
    d, mid = _first_long_leg(3)
    d = _with(d, boxes=())
    sc = _read_back(d, tmp_path)
    across = Wall("across", (mid[0] - 0.05, mid[1] - 0.05), (mid[0] + 0.05, mid[1] + 0.05), 0.0, 2.5)
    near = nearest(_read_back(_with(d, walls=(*d.world.walls, across)), tmp_path / "wall"))
    assert near.what == "across" and near.distance_m < 0.1
    tall = Box("tall", mid, (0.4, 0.4), 0.0, 0.0, 1.5)
    near = nearest(_read_back(_with(d, boxes=(tall,)), tmp_path / "tall"))
    assert near.what == "tall" and near.distance_m == 0.0
    # the same box 0.3 m high stands under the leg's band: the leg flies over it
    low = Box("low", mid, (0.4, 0.4), 0.0, 0.0, 0.3)
    assert nearest(_read_back(_with(d, boxes=(low,)), tmp_path / "low")) == nearest(sc)


def _with(d: Draw, **parts) -> Draw:
    return dataclasses.replace(d, world=dataclasses.replace(d.world, **parts))


def _first_long_leg(seed: int) -> tuple[Draw, tuple[float, float]]:
    """A draw whose first leg's middle is over 1.2 m from the start and the
    landing spot (so a box there is near that leg alone), and that middle."""
    got = []

    @settings(max_examples=200, phases=[Phase.generate], database=None, deadline=None)
    @hyp_seed(seed)
    @given(flights(faults=False))
    def collect(d):
        got.append(d)

    collect()
    for d in got:
        a, b, end = d.start, d.mission.waypoints[0], d.mission.waypoints[-1]
        mid = ((a.x + b.x) / 2, (a.y + b.y) / 2)
        if min(math.dist(mid, (a.x, a.y)), math.dist(mid, (end.x, end.y))) > 1.2:
            return d, mid
    raise AssertionError("no draw with a long first leg")


def test_a_seed_draws_the_same_flights_and_names_them_by_content():
    def names(seed: int) -> list[str]:
        got = []

        @settings(max_examples=8, phases=[Phase.generate], database=None, deadline=None)
        @hyp_seed(seed)
        @given(flights())
        def collect(d):
            got.append(d.texts("x")[0])

        collect()
        return got

    with seeded_draws():
        first = names(11)
    # what this process loads in between (a flight imports the plotting modules) changes nothing
    import harness.mapimport  # noqa: F401
    import harness.plots  # noqa: F401

    with seeded_draws():
        assert first == names(11) and len(set(first)) == len(first)
        assert first != names(12)


KEPT = sorted((Path(__file__).parent.parent / "fixtures" / "scenarios" / "fuzz").glob("*.toml"))
KEPT = [p for p in KEPT if not p.name.endswith(".world.toml")]


@pytest.mark.parametrize("path", KEPT, ids=[p.stem for p in KEPT])
def test_a_kept_failure_reads_keeps_its_clearance_and_says_what_fails(path):
    sc = load_scenario(path)
    assert nearest(sc).distance_m >= 0.6 - 1e-9
    head = [line for line in path.read_text().splitlines() if line.startswith("#")]
    assert any(line.startswith("# Fails:") for line in head), "the header says what fails and why"

"""The fixtures' bounds come from what the method does (docs/SCENARIOS.md 2.1): tight enough that
a navigator whose height is 5 cm off fails, loose enough that the reference's own flight passes.

Each fixture's golden run (the reference's accepted flight) is judged again with its estimate
raised by 5 cm. A navigator with that bias holds its estimate at the commanded height, so the
vehicle flies 5 cm low and the estimate is 5 cm above the truth: the same height error.
"""

from __future__ import annotations

import json
import math

import pytest

from harness import golden
from harness.fixtures import SCENARIOS, find_scenario
from harness.judge import Evidence, judge
from harness.mission import mission_path_map, waypoint_yaws_map
from harness.trajectory import Trajectory

BIAS_M = 0.05
FIXTURES = sorted(p.stem for p in SCENARIOS.glob("*.toml")
                  if (golden.golden_dir(p.stem) / "metrics.json").exists())


def _golden_evidence(name: str, bias_m: float) -> tuple[Evidence, dict]:
    sc = find_scenario(name)
    gold = golden.golden_dir(name)
    recorded = json.loads((gold / "metrics.json").read_text())["metrics"]
    est = Trajectory.read_tum(gold / "estimate.tum")
    est.xyz[:, 2] += bias_m
    ev = Evidence(Trajectory.read_tum(gold / "truth.tum"), est, mission_path_map(sc),
                  math.radians(sc.navigator.alpha_deg), flight_start=0.0,
                  landed=bool(recorded["landed"]), disarmed=bool(recorded["disarmed"]),
                  waypoint_yaw=waypoint_yaws_map(sc), estimate_only=sc.estimate_only)
    return ev, sc.criteria.judged()


def test_every_flying_fixture_bounds_its_height():
    for name in FIXTURES:
        sc = find_scenario(name)
        if not sc.estimate_only:
            assert sc.criteria.height_rmse_m is not None, f"{name} sets no height_rmse_m"


@pytest.mark.parametrize("name", FIXTURES)
def test_a_5_cm_height_bias_fails_the_fixture(name):
    ev, criteria = _golden_evidence(name, 0.0)
    if "height_rmse_m" not in criteria:
        pytest.skip(f"{name} judges no height (estimate-only, heading only)")
    honest = {x.criterion: x for x in judge(ev, criteria).lines}
    assert honest["height_rmse_m"].passed, f"the reference's own flight fails {name}'s bound"
    ev, _ = _golden_evidence(name, BIAS_M)
    biased = {x.criterion: x for x in judge(ev, criteria).lines}
    assert not biased["height_rmse_m"].passed, (
        f"{name}: a {BIAS_M} m height bias measures {biased['height_rmse_m'].measured} m, "
        f"within {biased['height_rmse_m'].bound}")

"""Every fixture scenario flies with the reference navigator in lockstep, passes its criteria and
stays within tolerance of its golden run; and a golden check can fail."""

import shutil

import numpy as np
import pytest

from harness import golden
from harness.fixtures import ORTHONAV, REPO, find_scenario
from harness.run import RunOptions, run_scenario
from harness.trajectory import Trajectory

FIXTURES = sorted(p.stem for p in (REPO / "fixtures" / "scenarios").glob("*.toml"))
pytestmark = [pytest.mark.e2e, pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built")]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    done = {}

    def get(name):
        if name not in done:
            out = tmp_path_factory.mktemp(name)
            done[name] = run_scenario(find_scenario(name), RunOptions(out=out, quiet=True))
        return done[name]

    return get


@pytest.mark.parametrize("name", FIXTURES)
def test_fixture_passes_and_matches_its_golden(name, runs):
    res = runs(name)
    assert (golden.golden_dir(name) / "metrics.json").exists(), f"no golden for {name}: hil golden update {name} --why ..."
    criteria = {x.criterion for x in res.verdict.lines}
    assert "golden_estimate_deviation_m" in criteria  # the golden comparison really ran
    assert res.passed, res.summary()


def test_a_perturbed_golden_fails_the_comparison(runs, tmp_path):
    res = runs("hall45")
    gold = tmp_path / "golden"
    shutil.copytree(golden.golden_dir("hall45"), gold)
    est = Trajectory.read_tum(gold / "estimate.tum")
    est.xyz[len(est) // 2:, 0] += 0.2  # the golden estimate moved 0.2 m half way through
    est.write_tum(gold / "estimate.tum")
    lines = {x.criterion: x for x in golden.compare(res.out, gold)}
    assert not lines["golden_estimate_deviation_m"].passed
    assert lines["golden_truth_deviation_m"].passed
    assert np.isclose(lines["golden_estimate_deviation_m"].measured, 0.2, atol=0.02)

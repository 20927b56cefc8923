"""Every fault in the catalogue has a scenario with an expected outcome: the reference navigator
rides through it within its bounds, or, where the fault is fatal, fails safe (holds and lands
without hitting anything). Each runs in lockstep with the fault scheduled on simulated time."""

import pytest
from mcap.reader import make_reader

from harness.faults import CATALOGUE
from harness.fixtures import ORTHONAV, REPO, find_scenario
from harness.run import RunOptions, run_scenario

FAULTS = sorted((REPO / "fixtures" / "scenarios" / "faults").glob("*.toml"))
pytestmark = [pytest.mark.e2e, pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built")]


def test_every_fault_kind_has_a_scenario():
    kinds = {f["kind"] for p in FAULTS for f in find_scenario(p).faults}
    missing = set(CATALOGUE) - kinds
    assert not missing, f"fault kinds without a scenario: {sorted(missing)}"


@pytest.mark.parametrize("path", FAULTS, ids=[p.stem for p in FAULTS])
def test_fault_scenario(path, tmp_path):
    sc = find_scenario(path)
    res = run_scenario(sc, RunOptions(out=tmp_path, quiet=True))
    assert res.passed, res.summary()
    # The faults are on the recording's timeline, each at its scheduled time.
    with open(res.files["mcap"], "rb") as f:
        fired = [m.log_time / 1e9 for _s, _c, m in make_reader(f).iter_messages(topics=["/faults"])]
    assert fired == pytest.approx(sorted(f["at_s"] for f in sc.faults), abs=1e-6)

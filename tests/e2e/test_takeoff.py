"""Taking off in a corridor keeps the position along its axis: the reference, at 40 Hz, used to
lose it while the far end wall was out of the tilted plane and fly into the west end wall
(docs/METHOD_NOTES.md "Take-off")."""

from pathlib import Path

import pytest

from harness.fixtures import ORTHONAV, find_scenario
from harness.run import RunOptions, run_scenario

TAKEOFF = Path(__file__).parent / "data" / "corridor_takeoff.toml"
pytestmark = [pytest.mark.e2e, pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built")]


def test_the_corridor_axis_survives_the_take_off(tmp_path):
    res = run_scenario(find_scenario(TAKEOFF), RunOptions(out=tmp_path, quiet=True))
    assert res.passed, res.summary()

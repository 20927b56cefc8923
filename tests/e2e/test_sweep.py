"""The severity sweep flies a fault kind at graded sizes and classifies every flight: survived,
failed safe or unsafe; its table says per kind the largest size survived and where it was unsafe."""

import pytest

from harness.faults import FaultError
from harness.fixtures import ORTHONAV
from harness.safety import FAILED_SAFE, SURVIVED, UNSAFE
from harness.sweep import plan, run_sweep, summary_rows

pytestmark = [pytest.mark.e2e, pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built")]


def test_a_sweep_plans_sizes_rates_and_bases():
    todo = plan(["drop_frames"], "full")
    sizes = sorted({s for _k, s, _b, _r, _sc in todo})
    assert sizes == [0.1, 0.3, 0.6, 1.2, 2.0, 5.0]
    assert {(b, r) for _k, _s, b, r, _sc in todo} == {("corridor", 10), ("corridor", 40), ("room", 10), ("room", 40)}
    sc = next(sc for _k, s, b, r, sc in todo if s == 2.0 and b == "room" and r == 10)
    assert sc.devices.lidar_h.rate_hz == 10.0 and sc.faults == ({"kind": "drop_frames", "at_s": 8.0, "duration_s": 2.0},)


def test_an_unknown_kind_or_depth_is_refused():
    with pytest.raises(FaultError, match="no severity sweep for fault kind 'meteor'"):
        plan(["meteor"], "quick")
    with pytest.raises(FaultError, match="depth 'deep'"):
        plan(["drop_frames"], "deep")


def test_a_gap_sweep_at_10_hz_in_the_corridor(tmp_path):
    points = run_sweep(["drop_frames"], "quick", None, tmp_path, workers=2, rates=[10])
    outcomes = {p.size: p.outcome for p in points}
    assert set(outcomes) == {0.3, 2.0} and set(outcomes.values()) <= {SURVIVED, FAILED_SAFE, UNSAFE}
    assert outcomes[0.3] == SURVIVED  # a gap under the navigator's reset, at 10 Hz
    # A 2 s gap at 1 m/s: the navigator brakes and dead-reckons, lockstep takes in what it sends
    # meanwhile, and the mission completes within its bounds (docs/CONTRACT.md "Lockstep").
    assert outcomes[2.0] == SURVIVED
    (row,) = summary_rows(points)
    assert row[0] == "drop_frames" and row[2] == "2"
    print(row)

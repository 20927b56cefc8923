"""Lockstep takes in what a navigator sends while the horizontal scanner is silent: through a 2 s
gap the reference's 10 Hz flight steps reach the autopilot as they are sent, the autopilot never
falls back to its offboard-loss failsafe, and the hop completes (docs/CONTRACT.md "Lockstep")."""

from pathlib import Path

import pytest
from foxglove_schemas_protobuf.Log_pb2 import Log
from mcap.reader import make_reader

from harness.fixtures import ORTHONAV, find_scenario
from harness.run import RunOptions, run_scenario

HOP_GAP = Path(__file__).parent / "data" / "hop_gap.toml"
pytestmark = [pytest.mark.e2e, pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built")]


def _recorded(mcap: Path) -> tuple[list[float], list[float], list[str]]:
    setpoints, estimates, logs = [], [], []
    with open(mcap, "rb") as f:
        for _s, ch, m in make_reader(f).iter_messages(topics=["/setpoint", "/estimate/pose", "/log"]):
            t = m.log_time / 1e9
            if ch.topic == "/setpoint":
                setpoints.append(t)
            elif ch.topic == "/estimate/pose":
                estimates.append(t)
            else:
                logs.append(Log.FromString(m.data).message)
    return setpoints, estimates, logs


def test_what_the_navigator_sends_during_a_gap_reaches_the_autopilot_in_time(tmp_path):
    sc = find_scenario(HOP_GAP)
    (gap,) = sc.faults
    t0, t1 = gap["at_s"], gap["at_s"] + gap["duration_s"]
    res = run_scenario(sc, RunOptions(out=tmp_path, quiet=True))
    assert res.passed, res.summary()
    setpoints, estimates, logs = _recorded(res.files["mcap"])
    # The flight's steps on the autopilot's clock (from 0.25 s of silence on), taken in as they
    # were sent: no silence of more than a step and a half anywhere in the gap (before, they
    # all waited for its end).
    first = t0 + 0.3
    during = [first] + [t for t in setpoints if first <= t <= t1] + [t1]
    assert max(b - a for a, b in zip(during, during[1:], strict=False)) < 0.15
    # The dead-reckoned pose went out as vision meanwhile, stamped when it arrived.
    assert sum(t0 + 0.5 < t < t1 for t in estimates) >= 10
    assert not any("offboard signal lost" in line or "no local position" in line for line in logs)
    assert not any("are off" in line for line in logs), "the holds were switched off"

"""A lockstep run whose navigator exits on its own ends where the navigator's data says, in every
run: here orthonav answers its last scan in full (estimate and setpoint, its mission failed after
the autopilot landed) and exits with status 1. However soon it exits, and however far the loop
has got by then, the run ends at the next scan, which it leaves unanswered; with the same
trajectories and the same messages in the recording, while every core is kept busy."""

import json
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from harness.fixtures import ORTHONAV, find_scenario
from harness.run import RunOptions, run_scenario

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
from load import Load  # noqa: E402

SCENARIO = Path(__file__).parent / "data" / "hop_vio_off.toml"
RUNS = 3
# The navigator's stderr (its own wall-clock costs, temporary paths) and the run's paths.
WALL_TOPICS = {"/log"}

pytestmark = [
    pytest.mark.e2e,
    pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built (make nav)"),
]


def _messages(mcap: Path) -> dict[str, list[tuple[int, bytes]]]:
    """Per topic, its messages in order as (log time, data); a link's bytes at one instant as
    one piece (how the navigator's writes were cut into reads is not the data)."""
    out: dict[str, list[tuple[int, bytes]]] = {}
    with open(mcap, "rb") as f:
        for _schema, channel, msg in make_reader(f).iter_messages(log_time_order=False):
            if channel.topic in WALL_TOPICS:
                continue
            rows = out.setdefault(channel.topic, [])
            if channel.topic.startswith("/raw/") and rows and rows[-1][0] == msg.log_time:
                rows[-1] = (msg.log_time, rows[-1][1] + msg.data)
            else:
                rows.append((msg.log_time, bytes(msg.data)))
    return out


def test_a_navigator_that_exits_after_its_answer_ends_the_run_at_the_next_scan(tmp_path):
    runs = []
    with Load():
        for i in range(RUNS):
            res = run_scenario(find_scenario(SCENARIO),
                               RunOptions(out=tmp_path / f"run{i}", quiet=True))
            assert res.end_reason == "navigator exited with status 1", res.summary()
            sim_s = json.loads(res.files["metrics"].read_text())["metrics"]["sim_time_s"]
            runs.append((res, sim_s, _messages(res.files["mcap"])))
    first, first_s, first_msgs = runs[0]
    ends = [sim_s for _res, sim_s, _msgs in runs]
    assert ends == [first_s] * RUNS, f"the runs ended at {ends} s"
    scans = first_msgs["/raw/lidar_h/tx"]
    # It ends at the instant a scan was written, the one after the last the navigator answered.
    assert scans[-1][0] == round(first_s * 1e9)
    assert first_msgs["/raw/mavlink/rx"][-1][0] < scans[-1][0]
    for res, _sim_s, msgs in runs[1:]:
        for name in ("truth", "estimate"):
            assert res.files[name].read_bytes() == first.files[name].read_bytes(), name
        assert msgs.keys() == first_msgs.keys()
        for topic, rows in first_msgs.items():
            assert msgs[topic] == rows, f"{topic} differs in run {res.out.name}"

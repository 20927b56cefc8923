"""Lockstep owes nothing to wall time: the same scenario flown several times while every core is
kept busy (busy processes with random short sleeps, started and stopped by the test) gives the
same bytes each way on every link, and the same trajectories; also through a gap in the
horizontal scans, where time holds until the navigator has settled instead of until it answers;
through malformed scans, whose telemetry at a scan's own instant once raced the scan (two
flights out of six differed under load before the scanner's port was written last); and through
the vertical scanner unplugged, which orthonav once reopened on its wall clock, wherever the
harness had got to (one flight of six differed under load; now it reopens at a frame), and
whose scan written at the unplug's instant the navigator once read or lost by how busy the
machine was (two flights of eight differed; now the port closes once the navigator has read
it); and through the horizontal scanner unplugged. No run stalls: a stall is time moved on by
the wall clock (the vertical scanner's return once held time 4 s for a reopen that waited for
a frame)."""

import sys
from pathlib import Path

import pytest

from harness.fixtures import ORTHONAV, find_scenario
from harness.record import read_run
from harness.run import RunOptions, run_scenario
from harness.scenario import Scenario

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
from load import Load  # noqa: E402

DATA = Path(__file__).parent / "data"
RUNS = {"hop": 4, "hop_gap": 2, "fault_malformed_scan": 2, "fault_vertical_disconnect": 2,
        "fault_disconnect": 2}

pytestmark = [
    pytest.mark.e2e,
    pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built (make nav)"),
]


def _scenario(name: str) -> Scenario:
    """The tests' own scenarios by name, else a fixture's (fault scenarios as fault_NAME)."""
    own = DATA / f"{name}.toml"
    return find_scenario(own if own.exists() else name)


@pytest.mark.parametrize("name", list(RUNS))
def test_every_byte_is_the_same_in_every_run_under_load(tmp_path, name):
    runs = []
    with Load():
        for i in range(RUNS[name]):
            res = run_scenario(_scenario(name),
                               RunOptions(out=tmp_path / f"run{i}", quiet=True))
            assert res.passed, res.summary()
            assert res.metrics["stalls"] == 0, f"run {i}: {res.metrics['stalls']} lockstep stalls"
            runs.append((res, read_run(res.files["mcap"]).link_bytes()))
    first, first_bytes = runs[0]
    assert len(first_bytes) >= 6  # both scanners and the autopilot, each way
    for res, link_bytes in runs[1:]:
        assert link_bytes.keys() == first_bytes.keys()
        for link, data in first_bytes.items():
            other = link_bytes[link]
            if other != data:
                i = next((k for k in range(min(len(data), len(other))) if data[k] != other[k]),
                         min(len(data), len(other)))
                pytest.fail(f"{link}: run {res.out.name} differs from run0 at byte {i} "
                            f"of {len(data)}")
        for name in ("truth", "estimate"):
            assert res.files[name].read_bytes() == first.files[name].read_bytes(), name

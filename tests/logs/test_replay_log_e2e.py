"""End to end: each recording replayed into the reference navigator in localize-only mode, its
estimate scored against the recording's reference poses."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from log_recordings import SimLog, simulate_sick, write_carmen, write_flaser

from harness.commands.replay_log import replay_log
from harness.fixtures import ORTHONAV

pytestmark = [
    pytest.mark.e2e,
    pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built (make nav)"),
]


@pytest.mark.parametrize("name", ["bag", "mcap", "mcap-ros1", "carmen", "foxglove"])
def test_replay_scores_orthonav(name: str, recordings: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "out"
    rc = replay_log(recordings[name], None, out, None, None)
    m = json.loads((out / "metrics.json").read_text())
    assert rc == 0, m
    assert m["end_reason"] == "end of log"
    assert m["answered"] == m["scans"] == 101
    assert m["ate_rmse_m"] < 0.1
    assert m["heading_rmse_deg"] < 2.0
    for f in ("estimate.tum", "reference.tum", "report.md"):
        assert (out / f).stat().st_size > 0


def test_a_tight_bound_fails(recordings: dict[str, Path], tmp_path: Path) -> None:
    assert replay_log(recordings["bag"], None, tmp_path / "out", None, None, max_ate=1e-6) == 1


def test_a_log_without_reference_poses_is_replayed_not_scored(sim: SimLog, tmp_path: Path) -> None:
    log = write_carmen(sim, tmp_path / "raw.log", raw=True)
    out = tmp_path / "out"
    assert replay_log(log, None, out, None, None) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["answered"] == 101 and m["pose_topic"] is None and "ate_rmse_m" not in m
    assert "not scored" in (out / "report.md").read_text()


def test_flaser_log_of_a_sick_scanner(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert replay_log(write_flaser(simulate_sick(), tmp_path / "sick.log"), None, out, None, None) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert (m["pp"]["ARES"], m["pp"]["AFRT"], m["pp"]["AMAX"]) == ("360", "90", "180")
    assert m["answered"] == 101 and m["ate_rmse_m"] < 0.1

"""End to end: each recording replayed into the reference navigator in localize-only mode, its
estimate scored against the recording's reference poses."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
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


def test_a_log_without_reference_poses_is_unscored_with_a_map_quality(sim: SimLog, tmp_path: Path) -> None:
    log = write_carmen(sim, tmp_path / "raw.log", raw=True)
    out = tmp_path / "out"
    assert replay_log(log, None, out, None, None) == 3  # UNSCORED, never a PASS
    m = json.loads((out / "metrics.json").read_text())
    assert m["verdict"] == "UNSCORED" and not m["passed"]
    assert m["answered"] == 101 and m["pose_topic"] is None and "ate_rmse_m" not in m
    # A good estimate of a room makes a crisp map: scans land within centimetres of each other.
    assert m["map_median_m"] < 0.03 and m["map_crisp"] > 0.8
    assert "UNSCORED" in (out / "report.md").read_text()
    assert 'skipped="1"' in (out / "junit.xml").read_text()


def test_the_map_quality_sees_a_bad_estimate(sim: SimLog, tmp_path: Path) -> None:
    # The same log with one scan in five misplaced by its own 0.5 m and 5 degrees: those scans
    # agree with no other, and the figures say so.
    from harness.logreplay.quality import map_points, map_quality
    from harness.logs import read_log

    log = read_log(write_carmen(sim, tmp_path / "r.log"))
    good = {k: (p[0], p[1], p[2], 0.0, p[3]) for k, p in enumerate(log.poses)}
    e = np.random.default_rng(0).normal(0.0, 1.0, (len(good), 3)) * [0.5, 0.5, math.radians(5)]
    e[np.arange(len(good)) % 5 != 0] = 0.0
    bad = {k: (t, x + e[k, 0], y + e[k, 1], z, yaw + e[k, 2]) for k, (t, x, y, z, yaw) in good.items()}
    qg, qb = map_quality(*map_points(log, good)), map_quality(*map_points(log, bad))
    assert qg["map_p90_m"] < 0.01 and qb["map_p90_m"] > 0.03
    assert qg["map_crisp"] > 0.95 and qb["map_crisp"] < 0.95


def test_flaser_log_of_a_sick_scanner(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert replay_log(write_flaser(simulate_sick(), tmp_path / "sick.log"), None, out, None, None) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert (m["pp"]["ARES"], m["pp"]["AFRT"], m["pp"]["AMAX"]) == ("360", "90", "180")
    assert m["answered"] == 101 and m["ate_rmse_m"] < 0.1

"""Issue 12's targets on the development log (a public office log beside the checkout, never
shipped): the whole 2100 scans replayed laser only (no odometry, no gyro) into the reference
navigator. Skipped where the log is absent."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from log_recordings import DEV_LOG

from harness.commands.replay_log import replay_log
from harness.fixtures import ORTHONAV

pytestmark = [
    pytest.mark.e2e,
    pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built (make nav)"),
    pytest.mark.skipif(not DEV_LOG.exists(), reason="the development log is not on this machine"),
]


def test_the_development_log_laser_only_holds_heading_and_position(tmp_path: Path) -> None:
    out = tmp_path / "out"
    rc = replay_log(DEV_LOG, None, out, None, None, max_ate=1.0, sensors="laser-only")
    m = json.loads((out / "metrics.json").read_text())
    assert m["answered"] == m["scans"] == 2100, m
    assert m["gyro"].startswith("none"), m["gyro"]
    # ATE RMSE at most 1.0 m and no pose more than 10 degrees off (orthonav with its surface
    # refinement and keyframe alignment: 0.101 m, 5.04 degrees; with neither 1.36 m, 9.2 deg).
    assert m["ate_rmse_m"] <= 1.0 and rc == 0, (m["ate_rmse_m"], rc)
    assert m["heading_max_deg"] <= 10.0, m["heading_max_deg"]
    # The relative error over 1 m, near the best peer's (small_gicp on the same replay: 0.0333 m,
    # 0.655 deg; orthonav 0.0330 m, 0.630 deg, and 0.060 m, 1.11 deg before the alignment).
    assert m["rpe_1m_m"] <= 0.04 and m["rpe_1m_deg"] <= 0.75, (m["rpe_1m_m"], m["rpe_1m_deg"])

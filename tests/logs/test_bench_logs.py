"""The real-recordings benchmark (tools/bench_logs.py): which logs it replays, that each one is a
log the replay reads as the scanner it stands for, and the table it writes."""

from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))

import bench_logs  # noqa: E402
import numpy as np  # noqa: E402

from harness.logreplay.run import load  # noqa: E402
from harness.logreplay.score import relative_error, score  # noqa: E402
from harness.trajectory import Trajectory  # noqa: E402


def test_without_shared_data_only_the_generated_logs_are_benchmarked(tmp_path: Path) -> None:
    logs = bench_logs.available_logs(tmp_path, shared=tmp_path / "no-shared")
    assert [log.path.name for log in logs] == ["room-utm30lx-10hz.log", "room-sick361-4hz.log"]
    utm, _ = load(logs[0].path, None, None, bench_logs.LASER_ONLY)
    sick, pp = load(logs[1].path, None, None, bench_logs.LASER_ONLY)
    assert (len(utm.scans[0].ranges), round(1 / utm.period_s())) == (1081, 10)
    # The public logs' scanner: 361 beams over 180 degrees at 4 Hz, with reference poses.
    assert (len(sick.scans[0].ranges), round(1 / sick.period_s())) == (361, 4)
    assert math.isclose(math.degrees(sick.scans[0].angle_increment), 0.5, rel_tol=1e-6)
    assert pp["ARES"] == "720" and sick.poses is not None and len(sick.poses) == len(sick.scans)


def test_the_development_log_comes_first_where_shared_data_holds_it(tmp_path: Path) -> None:
    data = tmp_path / "shared" / "data"
    data.mkdir(parents=True)
    (data / bench_logs.DEV_LOG).write_bytes(b"")
    logs = bench_logs.available_logs(tmp_path, shared=tmp_path / "shared")
    assert logs[0].path == data / bench_logs.DEV_LOG and len(logs) == 3


def test_section_has_a_row_per_log_and_navigator() -> None:
    rows = [{"log": "room", "navigator": nav, "scans": 41, "answered": 41, "ate_rmse_m": 0.05,
             "heading_max_deg": 1.25, "rpe_1m_m": 0.012, "rpe_1m_deg": 0.4, "cost_ms": 0.05}
            for nav in ("orthonav", "kiss-icp")]
    text = "\n".join(bench_logs.section(rows))
    assert "| room | orthonav | 0.050 | 1.2 | 0.012 | 0.40 | 0.050 | 41/41 |" in text
    assert text.count("| room |") == 2


def test_relative_error_is_the_error_per_metre_whatever_came_before() -> None:
    t = np.arange(0.0, 10.0, 0.1)
    ref = Trajectory(t, np.column_stack([0.5 * t, np.zeros_like(t), np.zeros_like(t)]), np.zeros_like(t))
    # 10 % too far along the path: 0.1 m per metre, however large the error has grown by then.
    long = Trajectory(t, ref.xyz * [1.1, 1.0, 1.0], np.zeros_like(t))
    m, deg = relative_error(ref, long)
    assert abs(m - 0.1) < 0.01 and deg < 1e-9
    # A single early slip of 1 m moves every later pose (ATE) but only one step's motion (RPE).
    slip = Trajectory(t, ref.xyz + np.where(t[:, None] > 1.0, [1.0, 0.0, 0.0], 0.0), np.zeros_like(t))
    s = score(ref, slip)
    assert s["ate_rmse_m"] > 0.9 and s["rpe_1m_m"] < 0.3
    # Shorter than one step of path: nothing to say.
    assert relative_error(Trajectory(t[:3], ref.xyz[:3], t[:3] * 0), Trajectory(t[:3], ref.xyz[:3], t[:3] * 0)) == (math.inf, math.inf)

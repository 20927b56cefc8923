"""End to end: each recording replayed into the reference navigator in localize-only mode, its
estimate scored against the recording's reference poses."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from log_recordings import DEV_LOG, SimLog, simulate_sick, write_carmen, write_flaser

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
    assert m["rpe_1m_m"] < 0.05 and m["rpe_1m_deg"] < 1.0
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


def test_a_replay_writes_what_hil_run_writes(recordings: dict[str, Path], tmp_path: Path) -> None:
    from harness.record import read_run

    out = tmp_path / "out"
    assert replay_log(recordings["bag"], None, out, None, None) == 0
    for f in ("report.md", "metrics.json", "junit.xml", "replay.png", "run.mcap"):
        assert (out / f).stat().st_size > 0, f
    m = json.loads((out / "metrics.json").read_text())
    assert m["verdict"] == "PASS" and 0 < m["cost_median_ms"] <= m["cost_p99_ms"]
    assert "navigator cost per scan" in (out / "report.md").read_text()
    assert 'failures="0"' in (out / "junit.xml").read_text()
    run = read_run(out / "run.mcap")
    links = run.link_bytes()
    assert links["lidar_h/rx"].startswith(b"SCIP2.0") or b"MD" in links["lidar_h/rx"]
    assert len(links["mavlink/tx"]) > 0 and len(links["mavlink/rx"]) > 0
    assert len(run.poses["/estimate/pose"]) == 101 and run.verdict["verdict"] == "PASS"


def test_a_sparse_log_is_warned_about(sim: SimLog, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # Every 8th scan only (0.4 m apart on the straight), as "corrected" keyframe logs are.
    p = write_carmen(sim, tmp_path / "dense.log")
    lines = p.read_text().splitlines()
    scans = [x for x in lines if x.startswith("ROBOTLASER1")]
    (tmp_path / "sparse.log").write_text("\n".join(scans[::8]) + "\n")
    out = tmp_path / "out"
    replay_log(tmp_path / "sparse.log", None, out, None, None)
    m = json.loads((out / "metrics.json").read_text())
    assert m["step_m"] > 0.3 and m["warnings"] and "sparse log" in m["warnings"][0]
    assert "warning: sparse log" in capsys.readouterr().err
    assert "warning: sparse log" in (out / "report.md").read_text()
    replay_log(p, None, tmp_path / "out2", None, None)
    assert json.loads((tmp_path / "out2" / "metrics.json").read_text())["warnings"] == []


def test_scan_order_replays_a_log_with_stuck_stamps(sim: SimLog, tmp_path: Path) -> None:
    p = write_carmen(sim, tmp_path / "stuck.log")
    p.write_text("\n".join(" ".join(w[:-3] + ["1.70000e+09", w[-2], "1.70000e+09"]) if w and w[0] == "ROBOTLASER1" else " ".join(w)
                           for w in (x.split() for x in p.read_text().splitlines())) + "\n")
    assert replay_log(p, None, tmp_path / "refused", None, None) == 2
    out = tmp_path / "out"
    assert replay_log(p, None, out, None, None, timestamps=["scan-order", "10"], end="60scan") == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["scans"] == m["answered"] == 60 and m["ate_rmse_m"] < 0.1
    assert m["timestamps"] == "scan-order 10 Hz"


def _gyro_messages(out: Path) -> tuple[list[float], list[int]]:
    """ATTITUDE yawspeed values and SYS_STATUS sensors-present masks the stub sent."""
    from pymavlink.dialects.v20 import common as mavlink

    from harness.record import read_run

    mav = mavlink.MAVLink(None)
    rates, present = [], []
    for msg in mav.parse_buffer(read_run(out / "run.mcap").link_bytes()["mavlink/tx"]) or []:
        if msg.get_type() == "ATTITUDE":
            rates.append(msg.yawspeed)
        elif msg.get_type() == "SYS_STATUS":
            present.append(msg.onboard_control_sensors_present)
    return rates, present


def test_the_logs_odometry_drives_the_gyro(recordings: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert replay_log(recordings["carmen"], None, out, None, None) == 0
    assert json.loads((out / "metrics.json").read_text())["gyro"] == "odometry ODOM lines"
    rates, _ = _gyro_messages(out)
    # The 30 deg/s left turn, clockwise-positive in the stub's FRD frame.
    assert min(rates) == pytest.approx(-math.radians(30.0), rel=0.05)


def test_laser_only_withholds_the_gyro(recordings: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert replay_log(recordings["carmen"], None, out, None, None, sensors="laser-only") == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["gyro"].startswith("none") and "laser-only" in m["gyro"]
    rates, present = _gyro_messages(out)
    assert rates and all(math.isnan(r) for r in rates)
    assert present and not any(p & 1 for p in present)  # MAV_SYS_STATUS_SENSOR_3D_GYRO


@pytest.mark.skipif(not DEV_LOG.exists(), reason="the development log is not on this machine")
def test_part_of_the_development_log_gives_every_output(tmp_path: Path) -> None:
    # Real scans (a SICK, FLASER lines, gzip), the first 150 only: every file, a score, a cost.
    out = tmp_path / "out"
    rc = replay_log(DEV_LOG, None, out, None, None, end="150scan")
    m = json.loads((out / "metrics.json").read_text())
    assert rc in (0, 1) and m["ran"] and m["answered"] == m["scans"] == 150
    assert m["gyro"] == "odometry ODOM lines" and m["ate_rmse_m"] is not None
    assert m["map_median_m"] is not None and m["cost_median_ms"] is not None
    for f in ("report.md", "junit.xml", "replay.png", "run.mcap", "estimate.tum", "reference.tum"):
        assert (out / f).stat().st_size > 0, f

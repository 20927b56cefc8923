"""The inputs public logs come in: compressed, old or damaged bags, broken stamps, parts of a
log, and the other sensors a log carries."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from log_recordings import SimLog, compress, write_carmen, write_imu_bag, write_old_bag

from harness.commands.replay_log import replay_log
from harness.logs import Bound, LogError, detect_format, read_log


@pytest.mark.parametrize("suffix", [".gz", ".bz2"])
def test_compressed_logs_are_read_as_the_format_under_the_suffix(
        suffix: str, recordings: dict[str, Path], tmp_path: Path, sim: SimLog) -> None:
    for name in ("carmen", "bag", "mcap"):
        src = tmp_path / recordings[name].name
        src.write_bytes(recordings[name].read_bytes())
        z = compress(src, suffix)
        log = read_log(z)
        assert len(log) == len(sim.times) and log.poses is not None and log.source == z


def test_a_compressed_log_without_a_telling_name_is_known_by_its_bytes(
        recordings: dict[str, Path], tmp_path: Path) -> None:
    bag = compress(recordings["bag"], ".gz", "capture.gz")
    mcap = compress(recordings["mcap"], ".bz2", "capture.bz2")
    assert detect_format(bag) == "bag" and detect_format(mcap) == "mcap"
    assert len(read_log(bag)) == 101


def test_a_damaged_compressed_file_names_the_compression(tmp_path: Path) -> None:
    p = tmp_path / "bad.log.gz"
    p.write_bytes(b"not gzip at all")
    with pytest.raises(LogError, match=r"bad\.log\.gz: not a readable gzip file"):
        read_log(p)


def test_errors_inside_a_compressed_log_name_the_file_given(tmp_path: Path) -> None:
    p = tmp_path / "notes.log"
    p.write_text("hello\n")
    with pytest.raises(LogError, match=rf"^{tmp_path}/notes\.log\.gz: no FLASER"):
        read_log(compress(p, ".gz"))


def test_an_old_bag_with_a_damaged_index_is_read_by_its_chunks(sim: SimLog, tmp_path: Path) -> None:
    log = read_log(write_old_bag(sim, tmp_path / "2010.bag"))
    assert len(log) == len(sim.times)
    np.testing.assert_allclose(log.scans[5].valid_ranges()[:50],
                               np.where(sim.ranges[5] > 30, np.inf, sim.ranges[5])[:50], atol=1e-4)
    assert any("index" in n and "scanning its chunks" in n for n in log.notes)


def test_an_old_bag_with_its_index_reads_too(sim: SimLog, tmp_path: Path) -> None:
    assert len(read_log(write_old_bag(sim, tmp_path / "2010.bag", damage_index=False))) == 101


def test_a_rosrecord_bag_is_refused_by_name(tmp_path: Path) -> None:
    p = tmp_path / "ancient.bag"
    p.write_bytes(b"#ROSRECORD V1.1\n" + bytes(200))
    with pytest.raises(LogError, match=r"ROS bag format 1\.1 \(#ROSRECORD V1\.1\) is not supported; only 2\.0"):
        read_log(p)


def test_a_bag_torn_before_its_first_message_gives_the_reason(recordings: dict[str, Path], tmp_path: Path) -> None:
    p = tmp_path / "torn.bag"
    p.write_bytes(recordings["bag"].read_bytes()[:300])
    with pytest.raises(LogError, match=r"torn\.bag: not a readable ROS 1 bag: \S"):
        read_log(p)


def _stuck(sim: SimLog, tmp_path: Path) -> Path:
    """The CARMEN log with its stamps rounded to six significant digits (all one value)."""
    p = write_carmen(sim, tmp_path / "stuck.log")
    lines = []
    for line in p.read_text().splitlines():
        w = line.split()
        if w and w[0] in ("ROBOTLASER1", "ODOM"):
            w[-3], w[-1] = f"{float(w[-3]):.6g}", f"{float(w[-1]):.6g}"
        lines.append(" ".join(w))
    p.write_text("\n".join(lines) + "\n")
    return p


def test_stuck_stamps_are_refused_with_the_way_through(sim: SimLog, tmp_path: Path) -> None:
    log = read_log(_stuck(sim, tmp_path))
    with pytest.raises(LogError, match=r"do not advance.*--timestamps scan-order RATE"):
        log.period_s()


def test_scan_order_replaces_the_stamps_and_matches_poses_by_index(sim: SimLog, tmp_path: Path) -> None:
    log = read_log(_stuck(sim, tmp_path), scan_order_hz=10.0)
    np.testing.assert_allclose([s.t for s in log.scans], np.arange(101) / 10.0)
    np.testing.assert_allclose(log.poses[:, 0], np.arange(101) / 10.0)
    np.testing.assert_allclose(log.poses[:, 1:], sim.poses[:, 1:], atol=2e-6)
    assert log.odometry is None and any("withheld" in n for n in log.notes)


def test_start_and_end_cut_the_log(recordings: dict[str, Path]) -> None:
    log = read_log(recordings["carmen"]).window(Bound.parse("2"), Bound.parse("5s"))
    assert len(log) == 31 and log.scans[0].t == pytest.approx(log.poses[0, 0] + 0.0, abs=1.0)
    assert log.poses[:, 0].min() >= log.scans[0].t - 1.0 - 1e-9
    log = read_log(recordings["carmen"]).window(Bound.parse("10scan"), Bound.parse("20scan"))
    assert len(log) == 10


def test_bound_syntax() -> None:
    assert Bound.parse("12.5") == Bound(12.5) and Bound.parse("300scan") == Bound(300.0, True)
    for bad in ("-1", "abc", "3.5scan", "nan"):
        with pytest.raises(ValueError):
            Bound.parse(bad)


@pytest.mark.parametrize("args, why", [
    ({"alpha_deg": 0.0}, "--alpha 0: the wall grid angle must be in (0, 180]"),
    ({"alpha_deg": 200.0}, "--alpha 200"),
    ({"alpha_deg": math.nan}, "--alpha nan"),
    ({"max_ate": 0.0}, "--max-ate 0: must be a positive"),
    ({"max_ate": -1.0}, "--max-ate -1"),
    ({"timestamps": ["scan-order", "0"]}, "the rate must be in (0, 1000] Hz"),
    ({"timestamps": ["scan-order", "fast"]}, "the rate is not a number"),
    ({"timestamps": ["sorted"]}, "expected 'recorded' or 'scan-order RATE'"),
    ({"start": "5", "end": "2"}, "--end 2 s is not after --start 5 s"),
    ({"start": "x"}, "--start 'x': expected seconds"),
    ({"sensors": "gyro"}, "--sensors 'gyro'"),
    ({"end": "1scan"}, "keep 1 of 101 scans"),
])
def test_bad_arguments_exit_2_before_anything_runs(args: dict, why: str, recordings: dict[str, Path],
                                                  tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert replay_log(recordings["carmen"], None, out, None, None, **args) == 2
    err = capsys.readouterr().err
    assert why in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()  # nothing left behind


def test_odometry_and_imu_are_read(recordings: dict[str, Path], sim: SimLog, tmp_path: Path) -> None:
    carmen = read_log(recordings["carmen"])
    assert carmen.odometry_topic == "ODOM lines" and len(carmen.odometry) == 101
    bag = read_log(recordings["bag"])
    # The bag's drifting /odom is odometry, not the reference (/ground_truth is).
    assert bag.odometry_topic == "/odom" and bag.pose_topic == "/ground_truth"
    assert read_log(recordings["mcap"]).odometry is None  # its only Odometry is the reference
    imu = read_log(write_imu_bag(sim, tmp_path / "imu.bag"))
    assert imu.imu_topic == "/imu" and imu.poses is None
    assert np.max(imu.imu[:, 3]) == pytest.approx(math.radians(30.0))
    assert imu.imu[0, 1] == 0.0 and imu.imu[0, 2] == 0.0


def test_the_gyro_reports_the_logs_heading_change_per_emulated_scan(
        recordings: dict[str, Path], sim: SimLog, tmp_path: Path) -> None:
    from harness.logreplay.motion import LogMotion

    for log in (read_log(recordings["carmen"]), read_log(write_imu_bag(sim, tmp_path / "i.bag"))):
        # Replayed twice as fast as the log's 10 Hz: the rates are over the replayed times.
        m = LogMotion(log, np.arange(len(log)) * 0.05)
        assert m.has_gyro
        # During the turn (6 s to 9 s: 30 deg/s), scan j-1 -> j turns 3 degrees in 0.05 s.
        assert m.yaw_rate(75) == pytest.approx(math.radians(3.0) / 0.05, rel=0.02)
        assert m.yaw_rate(20) == pytest.approx(0.0, abs=1e-6)
    rawlog = read_log(write_carmen(sim, tmp_path / "raw.log", raw=True))
    rawlog.odometry = None
    assert not LogMotion(rawlog, np.arange(len(rawlog)) * 0.1).has_gyro

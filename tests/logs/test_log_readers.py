"""Each reader returns the same scans and reference poses from the same recording, and a bad
input gives an error naming the file, the line or topic, and what was wrong."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from log_recordings import ANGLE_INC, ANGLE_MIN, BEAMS, RATE_HZ, SimLog, write_bag

from harness.commands.replay_log import replay_log
from harness.logreplay.scanner import LogSource, pp_table, scanner_model
from harness.logs import LaserLog, LogError, Scan, read_log

FORMATS = ["bag", "mcap", "mcap-ros1", "foxglove", "carmen"]


@pytest.mark.parametrize("name", FORMATS)
def test_reader_returns_the_recording(name: str, recordings: dict[str, Path], sim: SimLog) -> None:
    log = read_log(recordings[name])
    assert len(log) == len(sim.times)
    # Our own recordings stamp a scan at the end of its revolution, ROS and CARMEN at its start.
    t = np.array([s.t for s in log.scans]) - (1.0 / RATE_HZ if log.stamp == "end" else 0.0)
    np.testing.assert_allclose(t, sim.times, atol=2e-6, rtol=0)
    s0 = log.scans[0]
    assert len(s0.ranges) == BEAMS
    assert s0.angle_min == pytest.approx(ANGLE_MIN, abs=1e-6)
    assert s0.angle_increment == pytest.approx(ANGLE_INC, rel=1e-6)
    got = np.array([s.valid_ranges() for s in log.scans])
    # Same no-return beams in every format, however each spells them (inf, 0, max range).
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(sim.ranges))
    ok = np.isfinite(sim.ranges)
    np.testing.assert_allclose(got[ok], sim.ranges[ok], atol=1e-4, rtol=0)
    assert log.poses is not None
    np.testing.assert_allclose(log.poses[:, 0], sim.poses[:, 0], atol=2e-6, rtol=0)
    np.testing.assert_allclose(log.poses[:, 1:], sim.poses[:, 1:], atol=2e-6, rtol=0)


def test_bag_prefers_the_truth_topic_over_odometry(recordings: dict[str, Path]) -> None:
    assert read_log(recordings["bag"]).pose_topic == "/ground_truth"


def test_geometry_becomes_a_utm_pp_table(recordings: dict[str, Path]) -> None:
    pp = pp_table(read_log(recordings["bag"]))
    assert {k: pp[k] for k in ("ARES", "AMIN", "AMAX", "AFRT", "DMIN", "DMAX", "SCAN")} == {
        "ARES": "1440", "AMIN": "0", "AMAX": "1080", "AFRT": "540",
        "DMIN": "23", "DMAX": "30000", "SCAN": "600"}


def _log(n: int, angle_min: float, inc: float, period: float = 0.075) -> LaserLog:
    scans = [Scan(k * period, angle_min, inc, 0.0, 8.0, np.ones(n)) for k in range(3)]
    return LaserLog(Path("x.log"), scans).check()


def test_pp_table_of_a_sick_sweep() -> None:
    pp = pp_table(_log(181, -math.pi / 2, math.pi / 180))
    # 1 degree steps, the first beam 90 steps behind the front; DMIN never below the error codes.
    assert (pp["ARES"], pp["AMIN"], pp["AMAX"], pp["AFRT"], pp["SCAN"]) == ("360", "0", "180", "90", "800")
    assert pp["DMIN"] == "20" and pp["DMAX"] == "8000"


def test_pp_table_rejects_beams_off_any_step_grid() -> None:
    with pytest.raises(LogError, match="do not fit a whole number of steps"):
        pp_table(_log(800, -2.0, math.radians(0.3337)))


def test_replayed_revolutions_are_the_recorded_ranges_without_noise() -> None:
    from emulators.scip.scan import ScanSampler

    ranges = np.array([1.0, np.inf, 2.5, 0.0, np.nan, 9.0, 0.005] + [3.0] * 174)
    scans = [Scan(k * 0.1, -math.pi / 2, math.pi / 180, 0.02, 8.0, ranges * (k + 1)) for k in range(2)]
    log = LaserLog(Path("x.log"), scans).check()
    model = scanner_model(log)
    sampler = ScanSampler(model, LogSource(log), np.random.default_rng(1))
    for k in range(2):
        dist, _ = sampler.revolution(k * 0.1)
        want = (ranges * (k + 1))[:7]
        # inf, 0, nan, beyond range_max, below range_min: all the model's no-return code.
        no = model.errors.no_return
        expect = [round(want[0] * 1000), no, round(want[2] * 1000), no, no,
                  round(want[5] * 1000) if want[5] <= 8.0 else no, no]
        assert dist[:7].tolist() == expect
    assert sampler.revolution(0.2)[0][0] == model.errors.no_return  # past the end of the log


FLASER_LINE = "FLASER 181 " + " ".join(["2.000"] * 90 + ["81.910"] + ["3.000"] * 90) + \
    " 1.0 2.0 0.5 1.1 2.1 0.6 {t} host {t}"


def test_flaser_lines(tmp_path: Path) -> None:
    p = tmp_path / "old.log"
    p.write_text("\n".join(FLASER_LINE.format(t=f"{100 + 0.2 * k:.3f}") for k in range(3)) + "\n")
    log = read_log(p)
    s = log.scans[0]
    assert len(log) == 3 and log.scan_topic == "FLASER"
    assert s.angle_min == pytest.approx(-math.pi / 2) and s.angle_increment == pytest.approx(math.pi / 180)
    assert np.isinf(s.valid_ranges()[90]) and s.valid_ranges()[0] == 2.0
    np.testing.assert_allclose(log.poses[0], [100.0, 1.0, 2.0, 0.5])


def test_truncated_carmen_line(tmp_path: Path, recordings: dict[str, Path]) -> None:
    lines = recordings["carmen"].read_text().splitlines()
    i = next(k for k, x in enumerate(lines) if x.startswith("ROBOTLASER1"))
    lines[i + 4] = lines[i + 4][: len(lines[i + 4]) // 2]  # cut in the middle of the readings
    p = tmp_path / "cut.log"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(LogError, match=rf"cut\.log:{i + 5}: ROBOTLASER1: .*truncated"):
        read_log(p)


def test_carmen_line_cut_after_the_readings(tmp_path: Path) -> None:
    line = "ROBOTLASER1 0 -1.57 3.14 0.0174533 30 0.01 0 3 1 2 3 0 1 2 0.5 1 2 0.5 0 0"
    p = tmp_path / "short.log"
    p.write_text(line + "\n")
    with pytest.raises(LogError, match=r"short\.log:1: ROBOTLASER1: line ends 6 field\(s\) short"):
        read_log(p)


def test_carmen_bad_number(tmp_path: Path) -> None:
    p = tmp_path / "bad.log"
    p.write_text(FLASER_LINE.format(t="1.0").replace("3.000", "3,5", 1) + "\n")
    with pytest.raises(LogError, match=r"bad\.log:1: FLASER: the 181 readings: '3,5' is not a number"):
        read_log(p)


def test_not_a_carmen_log(tmp_path: Path) -> None:
    p = tmp_path / "notes.log"
    p.write_text("hello\n")
    with pytest.raises(LogError, match=r"notes\.log: no FLASER, ROBOTLASERn or RAWLASERn lines"):
        read_log(p)


@pytest.mark.parametrize("name", ["bag", "mcap"])
def test_unknown_topic(name: str, recordings: dict[str, Path]) -> None:
    with pytest.raises(LogError, match=r"no topic /nope \(LaserScan topics in the log: /scan\)"):
        read_log(recordings[name], topic="/nope")


def test_topic_of_the_wrong_type(recordings: dict[str, Path]) -> None:
    with pytest.raises(LogError, match=r"topic /odom is a nav_msgs/msg/Odometry, not a LaserScan"):
        read_log(recordings["bag"], topic="/odom")


def test_several_scan_topics_default_to_the_first(tmp_path: Path, sim: SimLog) -> None:
    p = write_bag(sim, tmp_path / "two.bag", scan_topic="/scan", extra_scan_topic="/a/scan")
    log = read_log(p)
    # `hil replay-log --topic` says: default, the first one; the report names the others.
    assert log.scan_topic == "/a/scan"
    assert log.notes == ["several LaserScan topics (/a/scan, /scan): replaying /a/scan; "
                         "choose another with --topic"]
    assert len(read_log(p, topic="/scan")) == len(sim.times)


def test_damaged_files(tmp_path: Path, recordings: dict[str, Path]) -> None:
    for name, suffix in (("bag", ".bag"), ("mcap", ".mcap")):
        p = tmp_path / f"half{suffix}"
        data = recordings[name].read_bytes()
        p.write_bytes(data[: len(data) // 2])
        with pytest.raises(LogError, match=rf"half\{suffix}: "):
            read_log(p)


def test_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert replay_log(tmp_path / "missing.bag", None, tmp_path / "out", None, None) == 2
    assert "missing.bag: no such file" in capsys.readouterr().err


def test_bag_reference_from_tf(tmp_path: Path, sim: SimLog) -> None:
    from log_recordings import scan_msg
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    # rosbags' ROS 1 store has no tf2_msgs: the bag carries the definition, as real bags do.
    ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
    t = ts.types
    p = tmp_path / "tf.bag"
    with Writer(p) as w:
        c_scan = w.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=ts)
        c_tf = w.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=ts)
        for k in range(len(sim.times)):
            tt, x, y, yaw = sim.poses[k]
            sec = int(tt)
            stamp = t["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((tt - sec) * 1e9)))

            def tr(parent: str, child: str, x: float, y: float, yaw: float,
                   stamp: object = stamp) -> object:
                return t["geometry_msgs/msg/TransformStamped"](
                    header=t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=parent),
                    child_frame_id=child,
                    transform=t["geometry_msgs/msg/Transform"](
                        translation=t["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
                        rotation=t["geometry_msgs/msg/Quaternion"](
                            x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))))

            msg = t["tf2_msgs/msg/TFMessage"](transforms=[
                tr("odom", "base_link", 0.0, 0.0, 0.0), tr("map", "base_link", x, y, yaw)])
            ns = int(round(tt * 1e9))
            w.write(c_tf, ns, ts.serialize_ros1(msg, "tf2_msgs/msg/TFMessage"))
            w.write(c_scan, ns, ts.serialize_ros1(scan_msg(ts, sim, k, True), "sensor_msgs/msg/LaserScan"))
    log = read_log(p)
    assert log.pose_topic == "tf map -> base_link"
    np.testing.assert_allclose(log.poses[:, 1:], sim.poses[:, 1:], atol=1e-6)


def test_a_navigator_that_exits_fails_the_replay(recordings: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert replay_log(recordings["carmen"], "true", out, None, None) == 1
    m = json.loads((out / "metrics.json").read_text())
    assert m["end_reason"] == "navigator exited with status 0" and m["answered"] == 0


def test_a_navigator_that_is_missing_is_bad_input(recordings: dict[str, Path], tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    assert replay_log(recordings["carmen"], "/nonexistent/nav {lidar_h}", tmp_path / "o", None, None) == 2
    assert "navigator not found: /nonexistent/nav" in capsys.readouterr().err


def test_own_recordings_give_their_alpha(recordings: dict[str, Path]) -> None:
    log = read_log(recordings["foxglove"])
    assert log.alpha_deg == 90.0 and log.stamp == "end" and log.pose_topic == "/truth/pose"
    assert read_log(recordings["mcap"]).alpha_deg is None

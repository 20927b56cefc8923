"""The replayed scanner declares the sweep of the sensor that took the log (PP SCAN, II SCSP, the
per-step timing of its scans), not the log's scan period, and still sends the scans at the log's
rate whatever interval the client's MD asks for (harness/logreplay/scanner.py)."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from log_recordings import DEV_LOG, SimLog, simulate_sick, write_carmen, write_flaser

from emulators.loop import SimClock
from emulators.scip import codec
from emulators.scip.device import ScipDevice
from harness.commands.replay_log import replay_log
from harness.errors import EXIT_USAGE
from harness.logreplay.motion import LogMotion
from harness.logreplay.options import ReplayOptions
from harness.logreplay.run import load
from harness.logreplay.scanner import LogSource, ScanSchedule, scanner_model
from harness.logs import LaserLog, Scan
from harness.logs.ros import scan_sweep


def _flaser(tmp_path: Path) -> Path:
    return write_flaser(simulate_sick(), tmp_path / "sick.log")  # a SICK at 10 Hz, FLASER lines


def test_a_sick_log_declares_the_sicks_75_hz_sweep_not_its_scan_period(tmp_path: Path) -> None:
    log, pp = load(_flaser(tmp_path), None, None)
    assert round(1 / log.period_s()) == 10
    assert pp["SCAN"] == "4500"  # 75 Hz; the scan period would say 600
    model = scanner_model(log)
    assert model.period_s == pytest.approx(1 / 75)
    # The per-step time a client derives from PP (docs/SCIP.md 2.12): the 180-degree field in
    # half a revolution, 6.7 ms, not 50 ms of a 10 Hz sweep.
    per_step = 60.0 / int(pp["SCAN"]) / int(pp["ARES"])
    assert (int(pp["AMAX"]) - int(pp["AMIN"])) * per_step == pytest.approx(1 / 150)
    assert "4500[rpm]" in model.scsp_default and "4500 rpm" in dict(model.vv)["PROD"]
    assert "SICK LMS" in log.sweep_source


def test_a_carmen_laser_type_names_its_sensor(sim: SimLog, tmp_path: Path) -> None:
    log, pp = load(write_carmen(sim, tmp_path / "urg.log"), None, None)  # type 2: Hokuyo URG
    assert pp["SCAN"] == "600" and "Hokuyo URG" in log.sweep_source
    text = (tmp_path / "urg.log").read_text().replace("ROBOTLASER1 2 ", "ROBOTLASER1 0 ")
    (tmp_path / "lms.log").write_text(text)
    log, pp = load(tmp_path / "lms.log", None, None)
    assert pp["SCAN"] == "4500" and "SICK LMS" in log.sweep_source


def test_a_laserscan_says_its_sweep() -> None:
    msg = SimpleNamespace(time_increment=1 / (40 * 1440), angle_increment=2 * math.pi / 1440,
                          scan_time=0.1)
    assert scan_sweep(msg) == (pytest.approx(0.025), "LaserScan time_increment")
    msg.time_increment = 0.0
    assert scan_sweep(msg) == (pytest.approx(0.1), "LaserScan scan_time")
    msg.scan_time = 0.0
    assert scan_sweep(msg) == (None, "")


def test_a_log_that_says_nothing_declares_its_scan_period_and_says_so(recordings: dict[str, Path]) -> None:
    log, pp = load(recordings["foxglove"], None, None)  # our own channels carry no timing
    assert pp["SCAN"] == "600" and "scan period" in log.sweep_source


def test_sweep_s_states_the_sweep(tmp_path: Path) -> None:
    log, pp = load(_flaser(tmp_path), None, None, ReplayOptions(sweep_s=0.025).check())
    assert pp["SCAN"] == "2400" and log.sweep_source == "--sweep-s"


@pytest.mark.parametrize("value, says", [(0.0, "must take"), (math.nan, "must take"),
                                         (-1.0, "must take"), (0.5, "longer than the log's scan period")])
def test_a_bad_sweep_is_a_usage_error(value: float, says: str, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    assert replay_log(_flaser(tmp_path), None, tmp_path / "out", None, None, sweep_s=value) == EXIT_USAGE
    err = capsys.readouterr().err
    assert says in err and "Traceback" not in err and err.count("\n") == 1


def _log(times: list[float]) -> LaserLog:
    ranges = np.full(181, 1.0)
    scans = [Scan(t, -math.pi / 2, math.pi / 180, 0.0, 8.0, ranges * (k + 1)) for k, t in enumerate(times)]
    log = LaserLog(Path("x.log"), scans).check()
    log.sweep_s, log.sweep_source = 1 / 75, "test"
    return log


def test_the_scans_arrive_at_the_logs_rate_whatever_the_md_interval() -> None:
    # Uneven stamps, as a logger keeping one revolution in about 17 writes them: the scans still
    # come one log period (the median, 0.235 s) apart, to a revolution, as replays always ran.
    times = [100.0, 100.235, 100.47, 100.58, 101.3, 101.535]
    log = _log(times)
    model = scanner_model(log)
    clock = SimClock()
    out: list[tuple[float, bytes]] = []
    dev = ScipDevice(model, clock, source=LogSource(log), instant=True,
                     sink=lambda b, t: out.append((t, b)), revolutions=ScanSchedule(log).revolutions)
    try:
        dev.feed(b"MD0000018001700\n")  # interval 7: every 8th revolution, had the log not said
        while len([b for _, b in out if b"\n99b\n" in b]) < len(times):
            t = dev.next_event_time()
            assert t is not None
            clock.now = t
            dev.advance(t)
    finally:
        dev.close()
    scans = [(t, b) for t, b in out if b"\n99b\n" in b]
    stamps_s = np.array([codec.decode(b.split(b"\n")[2][:4]) for _, b in scans]) / 1000
    # Each scan's timestamp is its revolution's start, within half a revolution (and the 1 ms
    # timer) of k periods after the first.
    want = stamps_s[0] + 0.235 * np.arange(len(times))
    assert np.max(np.abs(stamps_s - want)) <= 1 / 150 + 1e-3
    # And each carries the recorded ranges of its scan, in order.
    assert [codec.decode(b.split(b"\n")[3][:3]) for _, b in scans] == [1000 * (k + 1) for k in range(len(times))]


def test_the_gyro_rate_is_over_the_replayed_time_between_scans(sim: SimLog, tmp_path: Path) -> None:
    log, _ = load(write_carmen(sim, tmp_path / "c.log"), None, None)
    replayed = ScanSchedule(log).times()
    m = LogMotion(log, replayed)
    # During the turn (6 s to 9 s: 30 deg/s), scan j-1 -> j turns 3 degrees in 0.1 s.
    assert m.yaw_rate(75) == pytest.approx(math.radians(30.0), rel=0.02)


@pytest.mark.skipif(not DEV_LOG.exists(), reason="the development log is not on this machine")
def test_the_development_log_declares_a_sick_at_75_hz() -> None:
    log, pp = load(DEV_LOG, None, None)
    assert pp["SCAN"] == "4500" and round(1 / log.period_s(), 1) == 4.3
    r = ScanSchedule(log).revolution
    assert np.all(np.diff(r) >= 1) and 16 <= np.median(np.diff(r)) <= 19  # ~17 revolutions a scan

"""The reference navigator flies short scenarios end to end in lockstep, and the run's files say so."""

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from mcap.reader import make_reader

from harness.fixtures import ORTHONAV, find_scenario
from harness.run import RunOptions, run_scenario

HOP = Path(__file__).parent / "data" / "hop.toml"

pytestmark = [
    pytest.mark.e2e,
    pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built (make nav)"),
]


@pytest.fixture(scope="module")
def hop(tmp_path_factory):
    out = tmp_path_factory.mktemp("hop")
    return run_scenario(find_scenario(HOP), RunOptions(out=out, quiet=True))


def test_hop_passes(hop):
    assert hop.passed, hop.summary()
    assert hop.end_reason == "mission complete, navigator exited 0"
    m = hop.metrics
    assert m["landed"] and m["disarmed"] and m["collisions"] == []
    assert m["waypoints_reached"] == m["waypoints_total"] == 1
    assert m["stalls"] == 0


def test_recording_holds_the_flight(hop):
    with open(hop.files["mcap"], "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
        schemas = {summary.channels[cid].topic: summary.schemas.get(summary.channels[cid].schema_id) for cid in summary.channels}
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert schemas["/lidar_h/scan"].name == "foxglove.LaserScan"
    assert schemas["/truth/pose"].name == "foxglove.PoseInFrame"
    assert schemas["/world"].name == "foxglove.SceneUpdate"
    # One estimate per horizontal scan the navigator processed; scans at 40 Hz over the flight.
    assert counts["/estimate/pose"] == hop.metrics["estimates"]
    assert counts["/lidar_h/scan"] >= 0.9 * 40 * hop.sim_s
    for topic in ("/raw/lidar_h/rx", "/raw/lidar_h/tx", "/raw/lidar_v/tx", "/raw/mavlink/rx", "/raw/mavlink/tx"):
        assert counts.get(topic, 0) > 0, topic
    assert "hop" in meta["scenario"]["name"] and "seed" in meta["run"]


def test_report_files(hop):
    for key in ("report", "junit", "metrics", "truth", "estimate", "png"):
        assert hop.files[key].exists(), key
    doc = json.loads(hop.files["metrics"].read_text())
    assert doc["passed"] is True
    suite = ET.parse(hop.files["junit"]).getroot()
    assert suite.get("failures") == "0" and int(suite.get("tests")) >= 5
    # JUnit's time is wall seconds (as CI reads it); the simulated span is a property beside it.
    props = {p.get("name"): float(p.get("value")) for p in suite.iter("property")}
    assert props["sim_time_s"] == pytest.approx(hop.sim_s, abs=1e-3)
    assert 0 < float(suite.get("time")) <= hop.wall_s + 1e-3
    assert 0 < doc["wall_s"] <= hop.wall_s and doc["sim_s"] == pytest.approx(hop.sim_s)
    assert "PASS" in hop.files["report"].read_text()
    assert hop.files["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _device_bytes(mcap_path) -> dict[str, bytes]:
    from harness.record import read_run

    return read_run(mcap_path).link_bytes()


def test_lockstep_runs_are_deterministic(hop, tmp_path):
    again = run_scenario(find_scenario(HOP), RunOptions(out=tmp_path, quiet=True))
    assert again.files["estimate"].read_text() == hop.files["estimate"].read_text()
    assert again.files["truth"].read_text() == hop.files["truth"].read_text()
    # Every byte each way on every link, devices' and navigator's, is the same in both runs.
    first, second = _device_bytes(hop.files["mcap"]), _device_bytes(again.files["mcap"])
    assert first.keys() == second.keys() and len(first) >= 6
    for k in first:
        assert first[k] == second[k], k


def test_replay_gives_identical_navigator_bytes(hop):
    from harness.commands.replay import replay

    assert replay(hop.files["mcap"], nav=None) == 0


def test_report_is_rebuilt_from_the_recording_alone(hop, tmp_path):
    import json

    from harness.commands.report import rebuild_report

    assert rebuild_report(hop.files["mcap"], tmp_path) == 0
    rebuilt = json.loads((tmp_path / "metrics.json").read_text())["metrics"]
    assert rebuilt["ate_rmse_m"] == pytest.approx(hop.metrics["ate_rmse_m"], abs=2e-3)
    # What the poses alone do not hold (each estimate's own stamp) is in the recording too.
    for key in ("stamp_error_max_ms", "landing_error_m", "tracking_max_m", "yaw_error_max_deg"):
        assert rebuilt[key] == pytest.approx(hop.metrics[key], abs=2e-3), key
    assert (tmp_path / "flight.png").exists() and (tmp_path / "report.md").exists()


def test_preflight_battery_runs_its_list(tmp_path):
    import subprocess
    import sys

    battery = tmp_path / "battery.toml"
    battery.write_text(f'[[run]]\nscenario = "{HOP}"\n\n[[run]]\nscenario = "{HOP}"\nseed = 3\n')
    r = subprocess.run([sys.executable, "-m", "harness.cli", "preflight", "--battery", str(battery), "--out", str(tmp_path / "pf")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "preflight: PASS (2/2)" in r.stdout


def test_pytest_plugin_fixture(tmp_path):
    import subprocess
    import sys

    (tmp_path / "test_team.py").write_text(f"def test_hop(hil_run):\n    assert hil_run({str(HOP)!r}).passed\n")
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path)],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 passed" in r.stdout


def test_relative_output_directory_from_the_command_line(tmp_path):
    import subprocess
    import sys

    # `make demo` passes a relative --out; the navigator runs in its own work directory.
    r = subprocess.run([sys.executable, "-m", "harness.cli", "run", str(HOP), "--out", "rel", "--no-golden"],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "rel" / "report.md").exists()

"""Navigators that cannot fly: the run fails with a message that says why and leaves nothing behind."""

import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from harness.fixtures import find_scenario
from harness.run import RunOptions, run_scenario

HOP = Path(__file__).parent / "data" / "hop.toml"


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state != "Z"


def _no_leftovers(result) -> None:
    # Every pty link the rig made lives in a temporary directory that must be gone.
    for line in result.verdict.lines:
        assert line.criterion  # the verdict is well formed
    assert result.link_dir is not None and not result.link_dir.exists()
    assert result.files["mcap"].exists()
    with open(result.files["mcap"], "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None  # finalized: the summary section is only written by finish()


def test_missing_binary_is_reported_with_its_command(tmp_path):
    res = run_scenario(find_scenario(HOP), RunOptions(nav="/nonexistent/orthonav --x", out=tmp_path, quiet=True))
    assert not res.passed
    assert "navigator not found: /nonexistent/orthonav" in res.end_reason
    _no_leftovers(res)


def test_navigator_that_exits_at_once(tmp_path):
    nav = f"{sys.executable} -c \"import sys; sys.stderr.write('cannot open {{lidar_h}}\\n'); sys.exit(3)\""
    res = run_scenario(find_scenario(HOP), RunOptions(nav=nav, out=tmp_path, quiet=True))
    assert not res.passed
    assert res.end_reason == "navigator exited with status 3"
    assert "cannot open" in res.nav_stderr_tail
    failed = {x.criterion for x in res.verdict.failures()}
    assert "navigator_exit" in failed and "estimates" in failed
    assert "navigator stderr" in res.summary()
    _no_leftovers(res)


def test_navigator_that_never_answers_is_ended_with_its_children(tmp_path):
    # It opens the horizontal scanner and starts a stream, then never answers a scan; it also
    # leaves a child process behind, which must be ended with it.
    script = tmp_path / "mute.py"
    script.write_text(
        "import os, subprocess, sys, time, serial\n"
        "c = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)'])\n"
        "open(sys.argv[2], 'w').write(f'{os.getpid()} {c.pid}')\n"
        "s = serial.Serial(sys.argv[1], 115200, timeout=0.1)\n"
        "s.write(b'MD0000108001000\\n')\n"
        "while True:\n"
        "    s.read(4096)\n"
    )
    pidfile = tmp_path / "pids"
    res = run_scenario(
        find_scenario(HOP),
        RunOptions(nav=f"{sys.executable} {script} {{lidar_h}} {pidfile}", out=tmp_path / "out", quiet=True, stall_timeout_s=0.5),
    )
    assert not res.passed
    assert res.end_reason.startswith("navigator not answering")
    assert any(x.criterion == "navigator_answers" and not x.passed for x in res.verdict.lines)
    # Nothing of its process group survives, the child it left behind included.
    pids = [int(p) for p in pidfile.read_text().split()]
    assert len(pids) == 2
    for pid in pids:
        assert not _alive(pid), f"process {pid} survived the run"
    _no_leftovers(res)


def test_bad_fault_is_a_usage_error(tmp_path):
    import dataclasses

    from harness.faults import FaultError

    sc = dataclasses.replace(find_scenario(HOP), faults=({"kind": "meteor", "at_s": 1.0},))
    with pytest.raises(FaultError, match="fault kind 'meteor' is not supported"):
        run_scenario(sc, RunOptions(nav="true", out=tmp_path, quiet=True))


def test_a_shove_takes_an_impulse_and_the_old_velocity_key_says_what_to_write():
    from harness.faults import FaultError, validate

    assert validate({"kind": "shove", "at_s": 1.0, "impulse_ns": [0, 0.75, 0]}, "s")[2] == {
        "impulse_ns": [0, 0.75, 0]}
    with pytest.raises(FaultError, match=r"key 'dv' of a shove fault is no longer taken: .*`impulse_ns`"):
        validate({"kind": "shove", "at_s": 1.0, "dv": [0.5, 0, 0]}, "s")
    with pytest.raises(FaultError, match=r"key 'impulse_ns' of a shove fault must be 3 numbers"):
        validate({"kind": "shove", "at_s": 1.0, "impulse_ns": [0.5, 0]}, "s")


def test_faults_doc_lists_every_kind():
    from harness.faults import CATALOGUE

    doc = (Path(__file__).parents[2] / "docs" / "FAULTS.md").read_text()
    for kind in CATALOGUE:
        assert f"| `{kind}` |" in doc, f"docs/FAULTS.md does not describe {kind}"

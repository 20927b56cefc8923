"""`python -m emulators.scip`: ready line, serving a real client, clean exit on SIGTERM/SIGINT."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from scip_helpers import Client

from emulators.scip.codec import parse_reply

ROOT = Path(__file__).resolve().parents[2]


def _start(*args: str) -> tuple[subprocess.Popen, dict]:
    p = subprocess.Popen(
        [sys.executable, "-m", "emulators.scip", *args],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    ready = json.loads(p.stdout.readline())
    return p, ready


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_standalone_serves_and_exits_cleanly(tmp_path, sig):
    link = tmp_path / "hil" / "ttyACM0"
    p, ready = _start("--model", "UTM-30LX", "--link", str(link), "--pose", "4,4,90", "--seed", "7")
    try:
        assert ready == {"model": "UTM-30LX", "link": str(link), "slave": os.readlink(link)}
        c = Client(str(link))
        assert c.reply(b"QT").status == b"00"
        assert c.reply(b"BM").status == b"00"
        d = parse_reply(_gd(c)).data(3)
        # Facing +y from (4, 4) in the 10 m x 8 m room: the wall ahead is 4 m away.
        assert abs(int(d[540]) - 4000) < 200
        c.close()
    finally:
        p.send_signal(sig)
        assert p.wait(5) == 0, p.stderr.read()
    assert not os.path.lexists(link)


def _gd(c: Client, cmd: bytes = b"GD0000108001") -> bytes:
    c.send(cmd + b"\n")
    return c.read_message()


@pytest.mark.parametrize("flag", ["--world", "--height"])
def test_world_is_refused_with_where_to_go(tmp_path, flag):
    # The standalone scanner knows only its room; a floor plan is the harness's (hil devices).
    link = tmp_path / "ttyACM1"
    r = subprocess.run([sys.executable, "-m", "emulators.scip", "--link", str(link), flag, "x"],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2
    assert "hil devices --world" in r.stderr
    assert not os.path.lexists(link)


def test_help_says_where_worlds_are_served():
    r = subprocess.run([sys.executable, "-m", "emulators.scip", "--help"], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0
    assert "hil devices --world" in r.stdout and "--world" not in r.stdout.replace(
        "hil devices --world", "")


def test_bad_model_is_refused(tmp_path):
    r = subprocess.run([sys.executable, "-m", "emulators.scip", "--model", "LMS200", "--link",
                        str(tmp_path / "x")], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "LMS200" in r.stderr

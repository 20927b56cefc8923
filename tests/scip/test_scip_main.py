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
WORLD = ROOT / "fixtures" / "worlds" / "office_loop.toml"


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


@pytest.mark.skipif(not WORLD.exists(), reason="no fixture world")
def test_standalone_with_a_world_file(tmp_path):
    link = tmp_path / "ttyACM1"
    p, _ = _start("--model", "URG-04LX", "--link", str(link), "--instant", "--world", str(WORLD),
                  "--pose", "1.25,7,0")
    try:
        c = Client(str(link))
        c.send(b"SCIP2.0\n")
        assert c.read_message() == b"SCIP2.0\n0\n\n"
        assert c.reply(b"BM").status == b"00"
        d = parse_reply(_gd(c, b"GD0044072501")).data(3)
        assert len(d) == 682 and (d >= 20).sum() > 100  # real ranges, not only error codes
        c.close()
    finally:
        p.send_signal(signal.SIGTERM)
        assert p.wait(5) == 0, p.stderr.read()
    assert not os.path.lexists(link)


def test_bad_model_is_refused(tmp_path):
    r = subprocess.run([sys.executable, "-m", "emulators.scip", "--model", "LMS200", "--link",
                        str(tmp_path / "x")], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "LMS200" in r.stderr

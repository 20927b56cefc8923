"""`hil` as a user meets it: exit statuses, one-line errors, and Ctrl-C in the middle of a run."""

import signal
import subprocess
import sys
import time
from pathlib import Path

from mcap.reader import make_reader

HOP = Path(__file__).parent / "data" / "hop.toml"
HIL = [sys.executable, "-m", "harness.cli"]


def _hil(*args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([*HIL, *args], capture_output=True, text=True, timeout=120, **kw)


def test_missing_scenario_is_a_usage_error():
    r = _hil("run", "/nonexistent/scenario.toml")
    assert r.returncode == 2
    assert r.stderr.strip() == "hil: /nonexistent/scenario.toml: no such file"


def test_unknown_key_names_the_file_and_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(HOP.read_text().replace("seed = 7", "seed = 7\nsede = 8").replace('world = "room.toml"', f'world = "{HOP.parent / "room.toml"}"'))
    r = _hil("run", str(bad))
    assert r.returncode == 2
    assert str(bad) in r.stderr and "sede" in r.stderr


def test_bad_fault_kind_is_a_usage_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(HOP.read_text().replace('world = "room.toml"', f'world = "{HOP.parent / "room.toml"}"')
                   + '\n[[faults]]\nkind = "meteor"\nat_s = 1.0\n')
    r = _hil("run", str(bad), "--nav", "true")
    assert r.returncode == 2
    assert "fault kind 'meteor' is not supported" in r.stderr


MUTE_NAV = (
    "import os, signal, sys, time, serial\n"
    "if sys.argv[3] == 'deaf':  # a navigator that ignores the signals that ask it to end\n"
    "    signal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
    "    signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
    "s = serial.Serial(sys.argv[1], 115200, timeout=0.1)\n"
    "s.write(b'MD0000108001000\\n')\n"
    "got = b''\n"
    "while b'00P' not in got:  # acknowledged: the harness has the command (and recorded it)\n"
    "    got += s.read(64)\n"
    "open(sys.argv[2], 'w').write(str(os.getpid()))\n"
    "while True:\n"
    "    s.read(4096)\n"
)


def _interrupt_mid_run(tmp_path: Path, behaviour: str) -> tuple[subprocess.Popen, str, float, int]:
    """Start a run whose navigator streams and never answers, SIGINT it once the navigator is
    up, and wait for the end: (process, stderr, seconds from SIGINT to exit, navigator pid)."""
    ready = tmp_path / "ready"
    nav = tmp_path / "mute.py"
    nav.write_text(MUTE_NAV)
    out = tmp_path / "run"
    p = subprocess.Popen(
        [*HIL, "run", str(HOP), "--out", str(out), "--nav",
         f"{sys.executable} {nav} {{lidar_h}} {ready} {behaviour}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not (ready.exists() and ready.read_text()):  # the navigator is up and streaming
            assert p.poll() is None, p.communicate()
            assert time.monotonic() < deadline, "navigator never started"
            time.sleep(0.05)
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        _out, err = p.communicate(timeout=60)  # only a real hang reaches this
        took = time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()
    return p, err, took, int(ready.read_text())


def _finalized_topics(mcap: Path) -> set[str]:
    with open(mcap, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None  # the summary section is only written by finish()
    return {c.topic for c in summary.channels.values()}


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1][0] == "Z"  # a zombie has ended
    except FileNotFoundError:
        return True


def test_ctrl_c_mid_run_still_finalizes_the_recording(tmp_path):
    p, err, took, pid = _interrupt_mid_run(tmp_path, "obedient")
    print(f"Ctrl-C to exit: {took:.2f} s")
    assert p.returncode == 130, err
    topics = _finalized_topics(tmp_path / "run" / "run.mcap")
    assert "/verdict" in topics
    assert "/raw/lidar_h/rx" in topics  # the navigator's MD command was recorded
    assert _gone(pid)


def test_ctrl_c_ends_a_run_whose_navigator_ignores_signals(tmp_path):
    p, err, took, pid = _interrupt_mid_run(tmp_path, "deaf")
    print(f"Ctrl-C to exit with a navigator ignoring SIGTERM: {took:.2f} s")
    assert p.returncode == 130, err
    assert "/verdict" in _finalized_topics(tmp_path / "run" / "run.mcap")
    assert _gone(pid)  # killed, not left behind


def test_devices_serve_a_real_client_and_clean_up(tmp_path):
    import json

    import serial

    links = tmp_path / "hil"
    p = subprocess.Popen([*HIL, "devices", "--link-dir", str(links), "--gcs", "udpin:127.0.0.1:0"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        info = json.loads(p.stdout.readline())
        with serial.Serial(info["lidar_h"]["path"], 115200, timeout=2) as s:
            s.write(b"VV\n")
            reply = s.read_until(b"\n\n")
        assert reply.startswith(b"VV\n00P\nVEND:Hokuyo Automatic Co.,Ltd.;[\n")
        p.send_signal(signal.SIGINT)
        p.wait(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, p.stderr.read()
    assert not any(links.iterdir())  # every device link removed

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


def test_ctrl_c_mid_run_still_finalizes_the_recording(tmp_path):
    ready = tmp_path / "ready"
    nav = tmp_path / "mute.py"
    nav.write_text(
        "import sys, time, serial\n"
        "s = serial.Serial(sys.argv[1], 115200, timeout=0.1)\n"
        "s.write(b'MD0000108001000\\n')\n"
        "got = b''\n"
        "while b'00P' not in got:  # acknowledged: the harness has the command (and recorded it)\n"
        "    got += s.read(64)\n"
        "open(sys.argv[2], 'w').write('ok')\n"
        "while True:\n"
        "    s.read(4096)\n"
    )
    out = tmp_path / "run"
    p = subprocess.Popen(
        [*HIL, "run", str(HOP), "--out", str(out), "--nav", f"{sys.executable} {nav} {{lidar_h}} {ready}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not ready.exists():  # the navigator is up and streaming: the run is in its middle
            assert p.poll() is None, p.communicate()
            assert time.monotonic() < deadline, "navigator never started"
            time.sleep(0.05)
        p.send_signal(signal.SIGINT)
        out_text, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, out_text + err
    with open(out / "run.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic for c in summary.channels.values()}
    assert summary is not None and "/verdict" in topics
    assert "/raw/lidar_h/rx" in topics  # the navigator's MD command was recorded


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

"""`hil devices --link-h tcp:... --mavlink tcp:...`: the bench alone on network transports,
reached by the example SCIP client and pymavlink; SIGTERM ends it cleanly."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from pymavlink import mavutil

from examples.peers.scip_client import ScipClient

ROOT = Path(__file__).resolve().parents[2]


def test_devices_on_tcp(tmp_path):
    p = subprocess.Popen([sys.executable, "-m", "harness.cli", "devices", "--link-dir", str(tmp_path),
                          "--gcs", "udpin:127.0.0.1:0", "--link-h", "tcp:127.0.0.1:0",
                          "--mavlink", "tcp:127.0.0.1:0"],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        info = json.loads(p.stdout.readline())
        assert info["lidar_h"]["path"].startswith("tcp:127.0.0.1:")
        assert info["lidar_v"]["path"] == str(tmp_path / "ttyACM1")  # still a pty
        assert info["mavlink"]["companion"]["url"].startswith("tcp:127.0.0.1:")
        c = ScipClient(info["lidar_h"]["path"])
        c.start()
        got: list = []
        deadline = time.monotonic() + 5
        while len(got) < 3:
            assert time.monotonic() < deadline
            got += list(c.read_available())
            time.sleep(0.01)
        c.stop()
        conn = mavutil.mavlink_connection(info["mavlink"]["companion"]["url"])
        try:
            assert conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5) is not None
        finally:
            conn.close()
    finally:
        p.send_signal(signal.SIGTERM)
        assert p.wait(10) == 0, p.stderr.read()
        p.stdout.close()
        p.stderr.close()

"""orthonav's scanner on `tcp:HOST:PORT` reconnects like a serial path: the emulated Ethernet
scanner is cut off (the listener closed, as when it loses power) and comes back; orthonav
connects again, runs its handshake and streams."""

from __future__ import annotations

import subprocess

import pytest
from transport_helpers import Bench

from harness.fixtures import ORTHONAV

pytestmark = [pytest.mark.e2e, pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built")]

MISSION = """takeoff_height_m = 1.0
climb_speed_mps = 0.5
land_speed_mps = 0.3

[[waypoint]]
x = 1.0
y = 0.0
z = 1.0
yaw_deg = 0.0
speed_mps = 0.5
hold_s = 1.0
"""


def test_orthonav_reconnects_to_a_tcp_scanner(tmp_path):
    h = Bench("UTM-30LX-EW", "tcp:127.0.0.1:0")
    v = Bench("UTM-30LX-EW", "tcp:127.0.0.1:0")
    mission = tmp_path / "mission.toml"
    mission.write_text(MISSION)
    nav = None
    try:
        nav = subprocess.Popen([str(ORTHONAV), "--lidar-h", h.port.path, "--lidar-v", v.port.path,
                                "--mavlink", "udp:127.0.0.1:0", "--mission", str(mission),
                                "--alpha", "90", "--rate", "40"],
                               stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE)
        h.runner.wait_for(lambda: h.dev.streaming, wall_s=10)
        h.runner.call(lambda: h.port.unplug(h.clock.now))
        assert not h.runner.call(lambda: h.dev.streaming)
        h.runner.call(h.port.replug)
        h.runner.wait_for(lambda: h.port.connects == 2 and h.dev.streaming, wall_s=15)
    finally:
        if nav is not None:
            nav.terminate()
            _, err = nav.communicate(timeout=10)
            print(err.decode(errors="replace")[-1500:])
        h.close()
        v.close()

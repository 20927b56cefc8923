"""Links: the connection-string factory, loopback only, several UDP clients, taps, standalone."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pixhawk_helpers import free_udp_port
from pymavlink.dialects.v20 import common as M

from emulators.loop import EventLoop
from emulators.pixhawk import LinkError, PixhawkStub, SerialLink, UdpLink, make_link

ROOT = Path(__file__).resolve().parents[2]


def test_factory_accepts_pymavlink_and_mavsdk_spellings(tmp_path):
    for url in ("udpout:127.0.0.1:14999", "udpout://127.0.0.1:14999"):
        link = make_link(url)
        assert isinstance(link, UdpLink) and link.mode == "out"
        assert link.peers == [("127.0.0.1", 14999)] and link.local[0] == "127.0.0.1"
        link.close()
    port = free_udp_port()
    for url in (f"udpin:127.0.0.1:{port}", f"udpin://127.0.0.1:{port}", f"udp:127.0.0.1:{port}"):
        link = make_link(url)
        assert isinstance(link, UdpLink) and link.mode == "in" and link.local[1] == port
        link.close()
    for url in (str(tmp_path / "ttyS1"), f"serial:{tmp_path}/ttyS2:921600",
                f"serial://{tmp_path}/ttyS3:57600"):
        link = make_link(url)
        assert isinstance(link, SerialLink) and os.path.islink(link.path)
        link.close()
        assert not os.path.lexists(link.path)
    with pytest.raises(LinkError, match="loopback"):
        make_link("udpin:0.0.0.0:14550")
    with pytest.raises(LinkError, match="loopback"):
        make_link("udpout:10.0.0.1:14550")
    with pytest.raises(LinkError, match="expected"):
        make_link("tcp:127.0.0.1")


def _heartbeat_bytes(sysid: int) -> bytes:
    return M.MAVLink(None, sysid, 190).heartbeat_encode(6, 8, 0, 0, 4).pack(
        M.MAVLink(None, sysid, 190))


def test_udpin_serves_several_clients_and_taps_every_byte():
    port = free_udp_port()
    tapped: list[tuple[str, int, float]] = []
    stub = PixhawkStub(gcs=f"udpin:127.0.0.1:{port}", position_source="truth",
                       tap=lambda d, b, t: tapped.append((d, len(b), t)))
    loop = EventLoop(mode="lockstep")
    stub.attach(loop)
    clients = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2)]
    try:
        for i, c in enumerate(clients):
            c.bind(("127.0.0.1", 0))
            c.settimeout(1.0)
            c.sendto(_heartbeat_bytes(240 + i), ("127.0.0.1", port))
        loop.run(until=0.5)
        for c in clients:
            parser = M.MAVLink(None)
            got = []
            c.setblocking(False)
            while True:
                try:
                    got += parser.parse_buffer(c.recv(65536)) or []
                except BlockingIOError:
                    break
            assert any(m.get_type() == "HEARTBEAT" for m in got)
            assert any(m.get_type() == "ATTITUDE" for m in got)
        assert {d for d, _, _ in tapped} == {"rx", "tx"}
        assert sum(1 for d, _, _ in tapped if d == "rx") == 2
        assert all(0.0 <= t <= 0.5 for _, _, t in tapped)
        assert len(stub.links[0].peers) == 2
    finally:
        for c in clients:
            c.close()
        stub.close()
        loop.close()


def test_standalone_prints_links_runs_and_cleans_up(tmp_path):
    port = free_udp_port()
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", port))
    rx.settimeout(3.0)
    link = tmp_path / "hil" / "ttyS1"
    proc = subprocess.Popen(
        [sys.executable, "-m", "emulators.pixhawk", "--companion-link", str(link), "--gcs",
         f"udpout:127.0.0.1:{port}", "--position-source", "truth", "--start", "1,2,0,90"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        info = json.loads(proc.stdout.readline())
        assert info["pixhawk"]["companion"]["path"] == str(link)
        assert info["pixhawk"]["gcs"]["url"] == f"udpout:127.0.0.1:{port}"
        assert os.path.islink(link)
        parser = M.MAVLink(None)
        deadline = time.monotonic() + 3.0
        got: list = []
        while time.monotonic() < deadline and not any(
                m.get_type() == "LOCAL_POSITION_NED" for m in got):
            got += parser.parse_buffer(rx.recv(65536)) or []
        lpn = next(m for m in got if m.get_type() == "LOCAL_POSITION_NED")
        assert (lpn.x, lpn.y) == pytest.approx((2.0, 1.0), abs=1e-3)  # ENU (1, 2) in NED
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(5.0) == 0
        assert not os.path.lexists(link)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        rx.close()

"""SCIP over TCP (emulators/transports/tcp.py) with real clients: the example peer's SCIP client,
urg_library's Ethernet sequence over a plain socket, a lost and renewed connection, two clients
at once, the UST series' extra commands, and the standalone scanner on `--link tcp:...`."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from transport_helpers import Bench, LineSocket

from emulators.scip.codec import checksum, parse_reply
from emulators.transports import TransportError, parse_link
from examples.peers.scip_client import ScipClient

ROOT = Path(__file__).resolve().parents[2]


def _host_port(bench: Bench) -> tuple[str, int]:
    return bench.port.host, bench.port.port


@pytest.fixture
def bench():
    made: list[Bench] = []

    def make(model: str = "UTM-30LX-EW", link: str = "tcp:127.0.0.1:0", **kw) -> Bench:
        b = Bench(model, link, **kw)
        made.append(b)
        return b

    yield make
    for b in made:
        b.close()


def _scans(client: ScipClient, n: int, wall_s: float = 5.0) -> list:
    got: list = []
    deadline = time.monotonic() + wall_s
    while len(got) < n:
        assert time.monotonic() < deadline, f"only {len(got)} scans in {wall_s} s"
        got += list(client.read_available())
        time.sleep(0.005)
    return got


def test_link_strings():
    assert parse_link("tcp:127.0.0.1:10940").url == "tcp:127.0.0.1:10940"
    assert parse_link("tcp::10940").target == "127.0.0.1"  # loopback unless written out
    assert parse_link("tcp:10941").number == 10941
    assert parse_link("tcp:localhost").number == 10940
    assert parse_link("tcp://0.0.0.0:10940").target == "0.0.0.0"
    assert parse_link("tcp:127.0.0.1:10940?second=wait").second == "wait"
    assert parse_link("serial:/dev/ttyGS0:115200").number == 115200
    assert parse_link("serial:/dev/ttyGS0").number is None
    assert parse_link("/tmp/hil/ttyACM0").kind == "pty"
    assert parse_link("pty:/tmp/x").target == "/tmp/x"
    with pytest.raises(TransportError):
        parse_link("tcp:host:port")
    with pytest.raises(TransportError):
        parse_link("tcp:127.0.0.1:1?second=never")


def test_scip_client_streams_loses_the_connection_and_reconnects(bench):
    b = bench()
    host, port = _host_port(b)
    c = ScipClient(f"tcp:{host}:{port}")
    try:
        g = c.start()
        assert (g.amin, g.amax, g.afrt, g.scan_rpm) == (0, 1080, 540, 2400)
        scans = _scans(c, 8)
        assert all(len(s.ranges_mm) == 1081 for s in scans)
        stamps = [s.stamp_ms for s in scans]
        assert all(b2 - a == 25 for a, b2 in zip(stamps, stamps[1:], strict=False)), stamps
    finally:
        c.port.close()  # the connection goes away without a QT (a crash, a cable)
    b.runner.wait_for(lambda: not b.port.connected)
    assert not b.runner.call(lambda: b.dev.streaming)  # pitfall 1: the stream stopped
    c2 = ScipClient(f"tcp:{host}:{port}")
    try:
        c2.start()
        assert len(_scans(c2, 4)) >= 4
        assert b.runner.call(lambda: b.port.connects) == 2
    finally:
        c2.stop()


def test_urg_library_ethernet_sequence_over_a_socket(bench):
    # urg_open(URG_ETHERNET) connects and, with no bit rate to try, sends QT then PP; urg_node2
    # then reads VV and II (product, firmware, serial, status, state) and streams with sums
    # checked (docs/SCIP.md 6.1, 6.2).
    b = bench()
    s = LineSocket(*_host_port(b))
    try:
        s.send(b"\n")
        assert parse_reply(s.command(b"QT")).status == b"00"
        pp = parse_reply(s.command(b"PP")).info()
        assert pp["MODL"] == "UTM-30LX-EW" and pp["SCAN"] == "2400"
        vv = parse_reply(s.command(b"VV")).info()
        assert vv["PROT"] == "SCIP 2.2"
        ii = s.command(b"II")
        lines = ii.split(b"\n")
        assert len([x for x in lines[2:] if x]) == 7  # urg_library wants exactly 7 fields
        assert parse_reply(ii).info()["STAT"].startswith("Stable 000 no error")
        assert parse_reply(ii).info()["MESM"] == "000 Idle"
        s.send(b"MD0000108001000\n")
        assert s.read_message() == b"MD0000108001000\n00P\n\n"
        scan = s.read_message().split(b"\n")
        assert scan[:2] == [b"MD0000108001000", b"99b"]
        for line in scan[2:-2]:
            assert line[-1:] == checksum(line[:-1])  # urg_node2 checks every sum
        assert parse_reply(s.command(b"II")).info()["MESM"] == "004 Multi_scan"
        assert parse_reply(s.command(b"QT")).status == b"00"
    finally:
        s.close()


def test_second_client_takes_over(bench):
    b = bench()
    host, port = _host_port(b)
    first = LineSocket(host, port)
    second = None
    try:
        first.send(b"MD0000108001000\n")
        assert first.read_message().endswith(b"00P\n\n")
        first.read_message()  # a scan
        second = LineSocket(host, port)
        # The newcomer is served; the first connection is closed and its stream stopped.
        assert parse_reply(second.command(b"II")).info()["MESM"] == "000 Idle"
        with pytest.raises((EOFError, ConnectionResetError)):
            while True:
                first.read_message()
        assert b.runner.call(lambda: (b.port.connects, b.port.takeovers)) == (2, 1)
    finally:
        first.close()
        if second is not None:
            second.close()


def test_second_client_waits_until_the_first_leaves(bench):
    b = bench(link="tcp:127.0.0.1:0?second=wait")
    host, port = _host_port(b)
    first = LineSocket(host, port)
    second = LineSocket(host, port, timeout=0.4)  # connected in the backlog, unanswered
    try:
        assert parse_reply(first.command(b"VV")).status == b"00"
        second.send(b"QT\n")
        with pytest.raises(TimeoutError):
            second.read_message()
        first.close()
        second.sock.settimeout(2.0)
        assert second.read_message() == b"QT\n00P\n\n"
    finally:
        first.close()
        second.close()


def test_ust_sensor_state_time_sync_and_reboot(bench):
    # hokuyolx's connect: %ST (force standby), TM0, TM1 x N, TM2, PP, BM (docs/SCIP.md 6.5).
    b = bench("UST-10LX")
    s = LineSocket(*_host_port(b))
    try:
        assert s.command(b"%ST") == b"%ST\n00P\n000@\n\n"
        assert parse_reply(s.command(b"TM0")).status == b"00"
        assert s.command(b"%ST").split(b"\n")[2] == b"002B"
        t = [parse_reply(s.command(b"TM1")).timestamp for _ in range(3)]
        assert t == sorted(t)
        assert parse_reply(s.command(b"TM2")).status == b"00"
        assert parse_reply(s.command(b"PP")).info()["DMAX"] == "30000"
        assert parse_reply(s.command(b"BM")).status == b"00"
        assert s.command(b"%ST").split(b"\n")[2] == b"003C"
        assert parse_reply(s.command(b"RB")).status == b"01"
        assert parse_reply(s.command(b"RB")).status == b"00"
        assert s.command(b"%ST").split(b"\n")[2] == b"000@"
    finally:
        s.close()
    # The USB UTM-30LX has no %ST: 0E, as [LX] reports (docs/SCIP.md 6.5).
    u = bench("UTM-30LX")
    s = LineSocket(*_host_port(u))
    try:
        assert s.command(b"%ST") == b"%ST\n0Ee\n\n"
    finally:
        s.close()


def test_unplug_refuses_and_replug_serves(bench):
    b = bench()
    host, port = _host_port(b)
    b.runner.call(lambda: b.port.unplug(b.clock.now))
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection((host, port), timeout=1).close()
    b.runner.call(b.port.replug)
    s = LineSocket(host, port)
    try:
        assert parse_reply(s.command(b"QT")).status == b"00"
    finally:
        s.close()


def test_standalone_scanner_on_tcp():
    p = subprocess.Popen([sys.executable, "-m", "emulators.scip", "--model", "UST-10LX",
                          "--link", "tcp:127.0.0.1:0"], cwd=ROOT, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        ready = json.loads(p.stdout.readline())
        assert ready["url"].startswith("tcp:127.0.0.1:") and not ready["url"].endswith(":0")
        host, port = ready["url"][4:].rsplit(":", 1)
        c = ScipClient(f"tcp:{host}:{port}")
        c.start()
        assert len(_scans(c, 3)) >= 3
        c.stop()
    finally:
        p.send_signal(signal.SIGTERM)
        assert p.wait(5) == 0, p.stderr.read()
        p.stdout.close()
        p.stderr.close()

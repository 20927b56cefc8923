"""The stub's companion link on the new transports (emulators/pixhawk/links.py): TCP with
pymavlink's own TCP client, an existing serial device (a pty pair opened through pyserial), and
the spelling rule that keeps today's `serial:PATH:921600` a pty."""

from __future__ import annotations

import os
import select
import time
import tty

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as M
from transport_helpers import LoopThread

from emulators.loop import EventLoop
from emulators.pixhawk import LinkError, PixhawkStub, SerialLink, make_link
from emulators.pixhawk.links import DeviceSerialLink, TcpLink, is_existing_device


@pytest.fixture
def serve():
    made: list[tuple[PixhawkStub, LoopThread]] = []

    def make(companion: str) -> PixhawkStub:
        stub = PixhawkStub(companion=companion, position_source="truth")
        loop = EventLoop(mode="realtime")
        stub.attach(loop)
        made.append((stub, LoopThread(loop).start()))
        return stub

    yield make
    for stub, runner in made:
        try:
            runner.stop()
        finally:
            stub.close()
            runner.loop.close()


def _heartbeat() -> bytes:
    mav = M.MAVLink(None, 1, 191)
    return mav.heartbeat_encode(M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID,
                                0, 0, 0).pack(mav)


def test_spellings(tmp_path):
    # Today's form: a path that does not exist (or our own stale link into /dev/pts) is a pty.
    link = make_link(f"serial:{tmp_path}/ttyS1:921600")
    try:
        assert isinstance(link, SerialLink)
        assert not is_existing_device(link.path)  # a symlink into /dev/pts: ours
    finally:
        link.close()
    stale = tmp_path / "stale"
    os.symlink("/dev/pts/ptmx", stale)
    assert not is_existing_device(str(stale))
    master, slave = os.openpty()
    try:
        assert is_existing_device(os.ttyname(slave))
        with pytest.raises(LinkError, match="expected"):
            make_link("tcp:127.0.0.1")
        with pytest.raises(LinkError, match="loopback"):
            make_link("tcp:10.0.0.1:5760")
    finally:
        os.close(slave)
        os.close(master)


def test_tcp_companion_with_pymavlink(serve):
    stub = serve("tcp:127.0.0.1:0")
    link = stub.links[0].link
    assert isinstance(link, TcpLink)
    conn = mavutil.mavlink_connection(link.url, source_system=1, source_component=191)
    try:
        msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
        assert msg is not None and msg.get_srcSystem() == 1
        conn.write(_heartbeat())
        assert conn.recv_match(type="ATTITUDE", blocking=True, timeout=5) is not None
    finally:
        conn.close()


def test_existing_serial_device_companion(serve):
    master, slave = os.openpty()
    tty.setraw(master)
    path = os.ttyname(slave)
    os.close(slave)
    try:
        stub = serve(f"serial:{path}:921600")
        assert isinstance(stub.links[0].link, DeviceSerialLink)
        parser = M.MAVLink(None)
        got: list = []
        deadline = time.monotonic() + 5
        while not any(m.get_type() == "HEARTBEAT" for m in got):
            assert time.monotonic() < deadline, got
            r, _, _ = select.select([master], [], [], 0.2)
            if r:
                got += parser.parse_buffer(os.read(master, 65536)) or []
        os.write(master, _heartbeat())
    finally:
        os.close(master)

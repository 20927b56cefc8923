"""A port a fault unplugs, in lockstep: its master closes only once the navigator has read every
byte written before (a pty's hang-up discards what its client has not read, so a close at once
raced the navigator's reading of a scan written at the unplug's instant); time holds meanwhile.
A navigator that cannot be looked at loses those bytes, as on a real unplug."""

import os
import subprocess
import sys
import time

from emulators.loop import EventLoop, SimClock
from emulators.pty import PtyPort
from harness.devices import Unplugs
from harness.quiescence import NavigatorTree

# Opens the slave, says so, sleeps before reading (a navigator busy elsewhere), then counts the
# bytes it reads until the hang-up.
SLOW_READER = """
import os, sys, time
fd = os.open(sys.argv[1], os.O_RDWR | os.O_NOCTTY)
print("open", flush=True)
time.sleep(0.3)
n = 0
while True:
    try:
        data = os.read(fd, 4096)
    except OSError:
        break
    if not data:
        break
    n += len(data)
print(n, flush=True)
"""
SCAN = b"x" * 2000


def _unplug_a_written_scan(tmp_path, look: bool) -> tuple[int, EventLoop, PtyPort]:
    """A scan written to a slow reader and the port unplugged at the same instant; the loop run
    until time moves again; the bytes the reader got."""
    clock = SimClock()
    loop = EventLoop(clock, mode="lockstep", read_only_while_held=True)
    port = PtyPort(tmp_path / "ttyACM1")
    loop.add(port)
    unplugs = Unplugs(loop, [port], timeout_s=10.0)
    child = subprocess.Popen([sys.executable, "-c", SLOW_READER, port.path],
                             stdout=subprocess.PIPE, text=True)
    tree = NavigatorTree(child.pid) if look else None
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "open"
        port.poll_connection(clock.now)
        assert port.connected
        unplugs.watch(tree)
        assert port.write(SCAN, clock.now)
        port.unplug(clock.now)
        deadline = time.monotonic() + 10.0
        while loop.holding:
            assert time.monotonic() < deadline
            loop.run_once()
        got = int(child.stdout.readline())
        child.wait(5.0)
        return got, loop, port
    finally:
        child.kill()
        child.wait()
        if tree is not None:
            tree.close()
        port.close()


def test_an_unplugged_port_closes_once_the_navigator_has_read_it(tmp_path):
    got, loop, port = _unplug_a_written_scan(tmp_path, look=True)
    assert got == len(SCAN)
    assert loop.stats.holds == 1 and loop.stats.stalls == 0
    assert port.master_fd is None and not port.unplugging


def test_a_navigator_not_looked_at_loses_what_it_had_not_read(tmp_path):
    got, loop, _port = _unplug_a_written_scan(tmp_path, look=False)
    assert got == 0
    assert loop.stats.holds == 0


def test_while_unplugging_the_device_is_gone_but_its_master_stays(tmp_path):
    link = tmp_path / "ttyACM1"
    handed: list[tuple[PtyPort, float]] = []
    gone: list[float] = []
    port = PtyPort(link, on_disconnect=gone.append)
    port.defer_unplug = lambda p, now: handed.append((p, now))
    fd = os.open(port.path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    try:
        port.poll_connection(0.0)
        port.write(b"before", 0.0)
        port.unplug(1.5)
        assert handed == [(port, 1.5)] and gone == [1.5]
        assert not os.path.lexists(link) and not port.is_open and port.master_fd is not None
        assert not port.write(b"after", 1.5)
        port.poll_connection(1.6)  # no client is seen arriving on a closing port
        assert not port.connected and port.connects == 1
        assert os.read(fd, 100) == b"before"
        port.replug()  # a replug finishes the close first
        assert port.plugs == 2 and port.connects_this_plug == 0 and not port.unplugging
        assert _hung_up(fd)  # the old pty is gone for its client
    finally:
        os.close(fd)
        port.close()


def _hung_up(fd: int) -> bool:
    try:
        return os.read(fd, 100) == b""  # end of file
    except OSError:
        return True  # EIO


def test_two_holds_at_one_instant_both_hold(tmp_path):
    loop = EventLoop(SimClock(), mode="lockstep")
    flags = {"a": False, "b": False}
    loop.hold(lambda: flags["a"], 10.0, "a")
    loop.hold(lambda: flags["b"], 10.0, "b")
    flags["a"] = True
    loop.run_once()
    assert loop.holding
    flags["b"] = True
    loop.run_once()
    assert not loop.holding and loop.stats.stalls == 0

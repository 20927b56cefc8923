"""An existing serial device opened through pyserial (emulators/transports/serial.py): a pty
pair stands in for a USB-serial adapter or a gadget port, the emulator is given the slave's
path and the test plays the onboard computer on the master. Pacing is measured against the
line's bit rate (printed; the bounds are loose for a busy machine)."""

from __future__ import annotations

import os
import select
import time
import tty

import pytest
from transport_helpers import Bench

from emulators.outqueue import BITS_PER_BYTE
from emulators.scip.codec import parse_reply


@pytest.fixture
def line():
    """(master fd, slave path) of a fresh pty pair; the test's end is the master."""
    master, slave = os.openpty()
    tty.setraw(master)
    path = os.ttyname(slave)
    os.close(slave)  # the emulator opens it by path, as it would /dev/ttyUSB0
    yield master, path
    try:
        os.close(master)
    except OSError:
        pass


@pytest.fixture
def bench():
    made: list[Bench] = []

    def make(model: str, link: str, **kw) -> Bench:
        b = Bench(model, link, **kw)
        made.append(b)
        return b

    yield make
    for b in made:
        b.close()


def _read(master: int, wall_s: float) -> tuple[bytes, float | None, float | None]:
    """Everything for `wall_s`, with the wall times of the first and last byte."""
    out = bytearray()
    first = last = None
    deadline = time.monotonic() + wall_s
    while (left := deadline - time.monotonic()) > 0:
        r, _, _ = select.select([master], [], [], left)
        if not r:
            continue
        chunk = os.read(master, 65536)
        now = time.monotonic()
        first = first or now
        last = now
        out += chunk
    return bytes(out), first, last


def _command(master: int, cmd: bytes) -> bytes:
    os.write(master, cmd + b"\n")
    buf = b""
    deadline = time.monotonic() + 3
    while not buf.endswith(b"\n\n"):
        assert time.monotonic() < deadline, buf
        r, _, _ = select.select([master], [], [], 0.1)
        if r:
            buf += os.read(master, 4096)
    return buf


def test_commands_over_an_existing_device(line, bench):
    master, path = line
    b = bench("UTM-30LX", f"serial:{path}")
    assert b.port.path == f"serial:{path}" and b.port.connected
    assert parse_reply(_command(master, b"QT")).status == b"00"
    assert parse_reply(_command(master, b"PP")).info()["SCAN"] == "2400"
    assert b.runner.call(lambda: b.port.connects) == 1


@pytest.mark.parametrize("baud", [115200, 57600])
def test_stream_is_paced_at_the_line_rate(line, bench, baud):
    master, path = line
    b = bench("UTM-30LX", f"serial:{path}:{baud}")
    os.write(master, b"MD0000108001000\n")
    data, first, last = _read(master, 2.0)
    assert first is not None and last is not None and last > first
    # The first burst goes at once; the rate is what follows it.
    rate = (len(data) - 64) / (last - first)
    nominal = baud / BITS_PER_BYTE
    print(f"\nserial:{baud}: {len(data)} bytes in {last - first:.3f} s = {rate:.0f} B/s "
          f"(line {nominal:.0f} B/s, {rate / nominal:.2f} x)")
    assert 0.5 * nominal < rate < 1.25 * nominal
    dropped = b.runner.call(lambda: b.port.dropped_bytes)
    assert dropped > 0  # 136 kB/s of scans do not fit 11.5 kB/s: the queue overflows and drops


def test_without_a_rate_it_is_not_paced(line, bench):
    master, path = line
    bench("UTM-30LX", f"serial:{path}")
    os.write(master, b"MD0000108001000\n")
    data, first, last = _read(master, 1.0)
    assert first is not None
    rate = len(data) / 1.0
    print(f"\nserial (no rate): {rate:.0f} B/s")
    assert rate > 50_000  # 40 scans of ~3.4 kB a second


def test_a_dead_line_stops_the_stream(line, bench):
    master, path = line
    b = bench("UTM-30LX", f"serial:{path}")
    os.write(master, b"MD0000108001000\n")
    b.runner.wait_for(lambda: b.dev.streaming)
    os.close(master)  # the adapter is unplugged: the line hangs up
    b.runner.wait_for(lambda: not b.port.connected)
    assert not b.runner.call(lambda: b.dev.streaming)
    assert b.runner.call(lambda: b.port.failures) == 1

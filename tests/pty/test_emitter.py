"""The emitter (emulators/emitter.py): every write whole, in order per port, never before its
time; what waits is written on `finish`, dropped on `discard`; `stop` leaves no thread behind.
Nothing here bounds how late a write may be (that is a benchmark: tools/bench_realtime.py)."""

from __future__ import annotations

import os
import select
import threading
import time
import tty

import pytest

from emulators import pacewrite
from emulators.emitter import Emitter, pace, unpace
from emulators.loop import EventLoop
from emulators.pty import PtyPort


def wall_now(t: float) -> float:
    """A mapping where simulated seconds are monotonic seconds: deadlines are given directly."""
    return t


def read_exactly(fd: int, n: int, wall_s: float = 5.0) -> tuple[bytes, list[int]]:
    """`n` bytes from `fd`, and the clock after each read that returned some."""
    out, stamps = b"", []
    end = time.monotonic() + wall_s
    while len(out) < n:
        left = end - time.monotonic()
        assert left > 0, f"only {len(out)} of {n} bytes arrived"
        if select.select([fd], [], [], left)[0]:
            out += os.read(fd, n - len(out))
            stamps.append(time.monotonic_ns())
    return out, stamps


@pytest.fixture
def emitter():
    em = Emitter(wall_now).start()
    yield em
    em.stop()


@pytest.fixture
def pipes():
    made = []

    def make() -> tuple[int, int]:
        r, w = os.pipe()
        made.extend((r, w))
        return r, w

    yield make
    for fd in made:
        os.close(fd)


def test_each_port_gets_every_write_whole_and_in_order(emitter, pipes):
    (ra, wa), (rb, wb) = pipes(), pipes()
    t0 = time.monotonic() + 0.02
    want = {ra: b"", rb: b""}
    for i in range(60):
        for r, w, key in ((ra, wa, "a"), (rb, wb, "b")):
            data = f"{key}{i:03d}:".encode() * (1 + i % 7)
            # Some writes share an instant, some go back in time: order is the order handed over.
            emitter.submit(key, w, data, t0 + (i // 3) * 0.001 - (0.002 if i % 10 == 9 else 0))
            want[r] += data
    for r in (ra, rb):
        got, _ = read_exactly(r, len(want[r]))
        assert got == want[r]
    assert emitter.pending_bytes("a") == emitter.pending_bytes("b") == 0


def test_nothing_leaves_before_its_time(emitter, pipes):
    r, w = pipes()
    deadlines = [time.monotonic() + 0.01 + 0.003 * i for i in range(10)]
    for i, d in enumerate(deadlines):
        emitter.submit("p", w, b"%02d" % i, d)
    for i, d in enumerate(deadlines):
        got, stamps = read_exactly(r, 2)
        assert got == b"%02d" % i
        assert stamps[-1] >= int(d * 1e9), f"write {i} arrived before its deadline"


def test_the_rest_of_a_write_the_reader_cannot_take_yet_follows_in_order(emitter):
    master, slave = os.openpty()
    tty.setraw(slave)  # no line discipline between the two ends (emulators/pty.py)
    try:
        os.set_blocking(master, False)
        big = bytes(range(256)) * 2048  # 512 KiB: far more than a pty buffers
        emitter.submit("pty", master, big, time.monotonic())
        emitter.submit("pty", master, b"after", time.monotonic())
        got, _ = read_exactly(slave, len(big) + 5, wall_s=20)
        assert got == big + b"after"
    finally:
        os.close(master)
        os.close(slave)


def test_finish_writes_what_waits_at_once_and_discard_drops_it(emitter, pipes):
    r, w = pipes()
    later = time.monotonic() + 60
    emitter.submit("f", w, b"finished early", later)
    emitter.finish("f")
    assert read_exactly(r, 14)[0] == b"finished early"
    emitter.submit("d", w, b"stale", later)
    assert emitter.pending_bytes("d") == 5
    assert emitter.discard("d") == 5
    assert emitter.pending_bytes("d") == 0
    # After `finish`, a port's old descriptor is never written: a new submit brings its own.
    emitter.submit("f", w, b"new fd", time.monotonic())
    assert read_exactly(r, 6)[0] == b"new fd"
    assert not select.select([r], [], [], 0.05)[0], "a discarded write went out"


def test_a_write_nobody_can_read_is_counted_dropped(emitter):
    r, w = os.pipe()
    os.close(r)  # the reader is gone: the write fails (EPIPE)
    try:
        emitter.submit("gone", w, b"x" * 100, time.monotonic())
        deadline = time.monotonic() + 5
        while emitter.dropped_bytes("gone") < 100:
            assert time.monotonic() < deadline, "the failed write was never counted"
            time.sleep(0.001)
        assert emitter.pending_bytes("gone") == 0
    finally:
        os.close(w)


def test_stop_ends_the_thread_and_restores_the_interpreter():
    import sys
    before = sys.getswitchinterval()
    em = Emitter(wall_now).start()
    assert any(t.name == "emitter" for t in threading.enumerate())
    assert sys.getswitchinterval() < before
    em.stop()
    assert not any(t.name == "emitter" for t in threading.enumerate())
    assert sys.getswitchinterval() == before
    em.stop()  # twice is harmless


def test_the_python_writer_does_what_the_native_one_does(pipes):
    r, w = pipes()
    d = time.monotonic_ns() + 2_000_000
    results, done = pacewrite._write_at_python([(w, b"abc"), (-1, b"bad")], d, 100_000)
    assert results[0] == 3 and results[1] < 0 and done >= d
    if pacewrite.NATIVE:
        d = time.monotonic_ns() + 2_000_000
        results, done = pacewrite.write_at([(w, b"def"), (-1, b"bad")], d, 100_000)
        assert results[0] == 3 and results[1] < 0 and done >= d
    assert read_exactly(r, 6 if pacewrite.NATIVE else 3)[0] == (b"abcdef" if pacewrite.NATIVE else b"abc")


def test_a_paced_port_hands_over_counts_and_drops_as_the_queue_did(tmp_path):
    loop = EventLoop(mode="realtime")
    port = PtyPort(tmp_path / "ttyX", out_limit=100)
    emitter = pace(loop, [port])
    client = os.open(port.slave_path, os.O_RDWR | os.O_NOCTTY)
    try:
        assert loop.lead_s > 0 and port.emitter is emitter
        port.poll_connection(0.0)
        assert port.connected
        later = loop.clock.now + 30  # held back: the limit counts what waits in the emitter
        assert port.write(b"a" * 60, later)
        assert not port.write(b"b" * 60, later)
        assert port.dropped_bytes == 60 and port.queued_bytes == 60
        unpace(loop, [port], emitter)  # what waited goes out now, and the thread ends
        assert read_exactly(client, 60)[0] == b"a" * 60
        assert port.emitter is None and loop.lead_s == 0.0 and not emitter.running
    finally:
        os.close(client)
        port.close()
        unpace(loop, [port], emitter)  # harmless a second time
        loop.close()


def test_lockstep_is_never_paced():
    with pytest.raises(ValueError, match="lockstep"):
        pace(EventLoop(mode="lockstep"), [])


def test_what_waits_for_a_client_that_hung_up_is_dropped_not_retried(emitter):
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    try:
        emitter.submit("hup", master, b"z" * (512 * 1024), time.monotonic())
        deadline = time.monotonic() + 5
        while emitter.pending_bytes("hup") == 512 * 1024:  # the first part has gone into the pty
            assert time.monotonic() < deadline, "nothing was written"
            time.sleep(0.001)
        os.close(slave)
        slave = -1
        while emitter.pending_bytes("hup"):
            assert time.monotonic() < deadline, "the rest was neither written nor dropped"
            time.sleep(0.001)
        assert emitter.dropped_bytes("hup") > 0
        assert emitter.error is None
    finally:
        os.close(master)
        if slave >= 0:
            os.close(slave)


def test_the_loop_runs_lead_s_ahead_and_maps_its_time_back_without_it():
    from emulators.loop import Periodic
    wall = [100.0]
    loop = EventLoop(mode="realtime", wall=lambda: wall[0])
    loop.lead_s = 0.010
    fired: list[float] = []
    loop.add(Periodic(0.1, fired.append, start=0.1))
    wall[0] = 100.085  # 15 ms before the event's wall instant: not yet
    loop.run_once()
    assert fired == []
    wall[0] = 100.090  # 10 ms before it: the lead lets it run now, at its own simulated time
    loop.run_once()
    assert fired == [0.1] and loop.clock.now == 0.1
    assert loop.wall_at(0.1) == 100.1  # where an emitter writes what was sent at 0.1
    loop.close()

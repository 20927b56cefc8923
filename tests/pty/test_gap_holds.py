"""The holds taken while the horizontal scanner is silent: only then, after an iteration that wrote
to the navigator; and when the navigator cannot be looked at, none at all, with one note saying
why (an attached navigator's bytes then wait for the next scan's hold, as before)."""

import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from navigator_children import READER, SPINNER

from emulators.batch import OutputBatch
from emulators.loop import EventLoop, SimClock
from emulators.pty import PtyPort
from emulators.scip.device import ScipDevice
from harness.devices import GapHolds
from harness.quiescence import NavigatorTree


@dataclass
class Bench:
    clock: SimClock
    loop: EventLoop
    port: PtyPort
    gaps: GapHolds
    notes: list[tuple[float, str]]
    child: subprocess.Popen
    tree: NavigatorTree | None


@contextmanager
def _bench(tmp_path, script: str = READER, timeout_s: float = 1.0, look: bool = True) -> Iterator[Bench]:
    """A lockstep loop with the horizontal scanner and the autopilot's port, a child program
    connected to the port (watched as the navigator when `look`); everything closed after."""
    clock = SimClock()
    loop = EventLoop(clock, mode="lockstep", read_only_while_held=True)
    lidar_h = ScipDevice("UTM-30LX", clock, link=tmp_path / "ttyACM0", instant=True)
    port = PtyPort(tmp_path / "ttyS1")
    batch = OutputBatch()
    port.batch = batch
    loop.add(port)
    loop.add_flush(batch.flush)
    notes: list[tuple[float, str]] = []
    gaps = GapHolds(loop, lidar_h, [port], timeout_s, lambda t, text: notes.append((t, text)))
    child = subprocess.Popen([sys.executable, "-c", script, port.path])
    tree = None
    try:
        deadline = time.monotonic() + 5.0
        while not port.connected:
            assert time.monotonic() < deadline, "the reader never opened the port"
            loop.run_once()
        if look:
            tree = NavigatorTree(child.pid)
            gaps.watch(tree)
        else:
            gaps.watch(None, "an attached navigator")
        yield Bench(clock, loop, port, gaps, notes, child, tree)
    finally:
        child.kill()
        child.wait()
        if tree is not None:
            tree.close()
        port.close()
        lidar_h.close()


def test_holds_come_only_while_the_scanner_is_silent_and_only_after_a_write(tmp_path):
    with _bench(tmp_path) as b:
        clock, loop, port = b.clock, b.loop, b.port
        b.gaps.scan_held(0.0)  # interval: the model's 25 ms (no stream yet)
        holds = loop.stats.holds
        clock.now = 0.03  # within 1.5 intervals: not silent
        port.write(b"attitude", clock.now)
        loop.run_once()
        assert loop.stats.holds == holds and not loop.holding
        clock.now = 0.05  # silent, nothing written: nothing to wait for
        loop.run_once()
        assert not loop.holding
        port.write(b"attitude", clock.now)
        loop.run_once()
        assert loop.holding  # held until the reader has taken it in and waits again
        deadline = time.monotonic() + 5.0
        while loop.holding:
            assert time.monotonic() < deadline, "the hold never released"
            loop.run_once()
        assert clock.now == 0.05 and loop.stats.stalls == 0 and not b.notes


def test_without_a_navigator_to_look_at_there_are_no_holds_and_one_note(tmp_path):
    with _bench(tmp_path, look=False) as b:
        clock, loop, port = b.clock, b.loop, b.port
        b.gaps.scan_held(0.0)
        for k in range(1, 4):
            clock.now = 0.1 * k
            port.write(b"attitude", clock.now)
            loop.run_once()
            assert not loop.holding
        assert b.notes == [(0.1, "lockstep: holds while the horizontal scanner is silent are off: "
                                 "an attached navigator")]


def test_a_navigator_that_never_blocks_costs_one_stall_then_no_holds(tmp_path):
    with _bench(tmp_path, SPINNER, timeout_s=0.2) as b:
        clock, loop, port = b.clock, b.loop, b.port
        b.gaps.scan_held(0.0)
        clock.now = 0.1
        port.write(b"attitude", clock.now)
        loop.run_once()
        assert loop.holding
        deadline = time.monotonic() + 5.0
        while loop.holding:
            assert time.monotonic() < deadline, "the hold never ended"
            loop.run_once()
        assert loop.stats.stalls == 1
        for k in range(2, 5):
            clock.now = 0.1 * k
            port.write(b"attitude", clock.now)
            loop.run_once()
            assert not loop.holding
        assert len(b.notes) == 1 and "never settled within 0.2 s" in b.notes[0][1]

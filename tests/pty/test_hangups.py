"""Lockstep takes in a client hanging up only while time holds, and not at a hold the client's
last bytes release: a client that answers and hangs up is seen gone at the next hold, whenever
it closed (emulators/hangups.py)."""

import os

from emulators.loop import EventLoop, Periodic, SimClock
from emulators.pty import PtyPort

STEP_S = 0.004


class Bench:
    """A lockstep loop that reads only while held, one port and a clock that ticks."""

    def __init__(self, tmp_path) -> None:
        self.clock = SimClock()
        self.loop = EventLoop(self.clock, mode="lockstep", read_only_while_held=True)
        self.got = bytearray()
        self.gone_at: list[float] = []
        self.port = PtyPort(tmp_path / "ttyS1", on_bytes=lambda data, t: self.got.extend(data),
                            on_disconnect=self.gone_at.append)
        self.loop.add(self.port)
        self.loop.add(Periodic(STEP_S, lambda t: None))
        self.client = os.open(self.port.path, os.O_RDWR | os.O_NOCTTY)

    def hold_until(self, released, iterations: int = 200) -> None:
        """Hold time until `released()`, at most `iterations` iterations (a hold left standing)."""
        self.loop.hold(released, timeout_s=30.0)
        for _ in range(iterations):
            self.loop.run_once()
            if not self.loop.holding:
                return

    def run(self, iterations: int) -> None:
        for _ in range(iterations):
            self.loop.run_once()

    def close(self) -> None:
        if self.client is not None:
            os.close(self.client)
        self.port.close()
        self.loop.close()


def test_a_hang_up_waits_for_a_hold_and_is_taken_in_at_its_instant(tmp_path):
    b = Bench(tmp_path)
    try:
        b.run(1)
        assert b.port.connected
        os.close(b.client)
        b.client = None
        b.run(20)  # time runs: the hang-up waits
        assert b.port.connected and b.gone_at == []
        t_hold = b.clock.now
        assert t_hold >= 19 * STEP_S
        b.hold_until(lambda: False, iterations=5)  # a hold nothing releases
        assert b.gone_at == [t_hold] and not b.port.connected
        assert b.clock.now == t_hold
    finally:
        b.close()


def test_a_client_that_answers_and_hangs_up_is_seen_gone_at_the_next_hold(tmp_path):
    b = Bench(tmp_path)
    try:
        b.run(1)
        b.loop.hold(lambda: b.got == b"answer", timeout_s=30.0)
        os.write(b.client, b"answer")  # the answer, then gone, before the loop looks again
        os.close(b.client)
        b.client = None
        t_answer = b.clock.now
        for _ in range(200):
            b.loop.run_once()
            if not b.loop.holding:
                break
        assert b.got == b"answer"
        assert b.gone_at == [], "taken in at the hold its last bytes released"
        b.run(10)
        t_next = b.clock.now
        assert t_next > t_answer
        b.hold_until(lambda: False, iterations=5)
        assert b.gone_at == [t_next]
    finally:
        b.close()


def test_a_client_arriving_is_taken_in_at_once_hold_or_not(tmp_path):
    # What holds time while a navigator sets up its devices waits for it (harness/devices.py).
    b = Bench(tmp_path)
    try:
        b.run(1)
        assert b.port.connected and b.port.connects == 1
        os.close(b.client)
        held = [True]
        b.hold_until(lambda: not held[0], iterations=5)
        assert not b.port.connected
        held[0] = False  # the hold ends
        b.run(3)
        t = b.clock.now
        b.client = os.open(b.port.path, os.O_RDWR | os.O_NOCTTY)
        b.run(1)  # time runs
        assert b.port.connected and b.port.connects == 2 and b.clock.now > t
    finally:
        b.close()

"""`LinkImpairment` as the stub's companion filter: transparent while inactive, loss and
corruption on whole messages, latency on the loop with the order kept, the way back spoiled only
with `both_ways`."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from pymavlink.dialects.v20 import common as M

from emulators.loop import EventLoop, LoopDevice
from emulators.pixhawk import PixhawkStub, Vehicle
from emulators.pixhawk.impairment import LinkImpairment


class _WireLink(LoopDevice):
    """A link that keeps what goes on the wire, with its simulated time."""

    url = "wire"
    on_bytes = None
    tap = None

    def __init__(self) -> None:
        self.sent: list[tuple[float, bytes]] = []

    def send(self, data: bytes, now: float) -> None:
        self.sent.append((now, data))

    def close(self) -> None:
        pass

    def describe(self) -> dict:
        return {}


def _collect() -> tuple[list[tuple[float, bytes]], Callable[[bytes, float], None]]:
    got: list[tuple[float, bytes]] = []
    return got, lambda d, t: got.append((t, d))


def test_inactive_it_passes_everything_and_draws_nothing():
    rng = np.random.default_rng(1)
    imp = LinkImpairment(rng)
    imp.loss, imp.corrupt, imp.latency_s, imp.until = 1.0, 1.0, 0.5, 2.0
    state = rng.bit_generator.state
    got, send = _collect()
    imp.out(b"out", 2.0, send)  # `until` is exclusive
    imp.into(b"back", 3.0, send)
    assert got == [(2.0, b"out"), (3.0, b"back")]
    assert rng.bit_generator.state == state and imp.next_event_time() is None


def test_loss_and_corruption_act_on_whole_messages_out_only():
    imp = LinkImpairment(np.random.default_rng(2))
    imp.until = math.inf
    imp.loss = 1.0
    got, send = _collect()
    imp.out(b"lost", 0.0, send)
    imp.into(b"kept", 0.0, send)
    assert got == [(0.0, b"kept")] and imp.lost == 1
    imp.loss, imp.corrupt = 0.0, 1.0
    imp.out(b"\x00" * 8, 1.0, send)
    flipped = np.unpackbits(np.frombuffer(got[-1][1], np.uint8)).sum()
    assert got[-1][0] == 1.0 and flipped == 1 and imp.corrupted == 1


def test_both_ways_spoils_what_the_navigator_sends():
    imp = LinkImpairment(np.random.default_rng(3))
    imp.until, imp.loss, imp.both_ways = math.inf, 1.0, True
    got, send = _collect()
    imp.into(b"x", 0.0, send)
    assert got == [] and imp.lost == 1


def test_latency_delays_on_the_loop_and_keeps_order():
    imp = LinkImpairment(np.random.default_rng(4))
    imp.until, imp.latency_s = 1.0, 0.2
    got, send = _collect()
    imp.out(b"a", 0.5, send)
    imp.latency_s = 0.05  # shorter: still not before what waits
    imp.out(b"b", 0.6, send)
    imp.out(b"c", 1.0, send)  # inactive now, but queued behind the late ones
    assert got == [] and imp.next_event_time() == 0.7
    loop = EventLoop(mode="lockstep")
    loop.add(imp)
    loop.run(stop=lambda: imp.next_event_time() is None)
    assert got == [(0.7, b"a"), (0.7, b"b"), (1.0, b"c")]
    imp.out(b"d", 1.5, send)  # queue empty again: straight through
    assert got[-1] == (1.5, b"d")


def test_the_stub_sends_and_reads_through_its_companion_filter():
    wire = _WireLink()
    imp = LinkImpairment(np.random.default_rng(5))
    stub = PixhawkStub(Vehicle(), companion=wire, companion_filter=imp, position_source="truth")
    loop = EventLoop(mode="lockstep")
    stub.attach(loop)
    assert stub.devices()[-1] is imp and stub.links[0].filter is imp
    imp.until, imp.latency_s = 0.5, 0.1
    loop.run(until=0.3)
    # Nothing left before 0.1 s: the first heartbeat and streams at t=0 come out 0.1 s late.
    assert wire.sent and min(t for t, _ in wire.sent) >= 0.1 - 1e-12
    # The way in: a heartbeat from the navigator reaches the stub through `into`.
    imp.until, imp.loss, imp.both_ways = math.inf, 1.0, True
    hb = M.MAVLink(None, 245, 190).heartbeat_encode(M.MAV_TYPE_ONBOARD_CONTROLLER,
                                                    M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    wire.on_bytes(hb.pack(M.MAVLink(None, 245, 190)), 0.3)
    assert stub.counters.messages == 0 and imp.lost >= 1
    imp.loss = 0.0
    wire.on_bytes(hb.pack(M.MAVLink(None, 245, 190)), 0.3)
    assert stub.counters.messages == 1

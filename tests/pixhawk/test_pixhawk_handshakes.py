"""Stateful property test of the command handshakes: any interleaving of commands, setpoints,
vision and elapsed time keeps PX4's rules (one ACK per command, OFFBOARD only on a fresh signal,
no arming without a position, the heartbeat always tells the current mode and arming)."""

from __future__ import annotations

import math

from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule
from pymavlink.dialects.v20 import common as M

from emulators.loop import EventLoop, LoopDevice
from emulators.pixhawk import PixhawkStub, Vehicle


class _CaptureLink(LoopDevice):
    """A link that keeps what the stub sends, parsed."""

    url = "capture"
    on_bytes = None
    tap = None

    def __init__(self) -> None:
        self.parser = M.MAVLink(None)
        self.msgs: list = []

    def send(self, data: bytes, now: float) -> None:
        self.msgs += self.parser.parse_buffer(data) or []

    def close(self) -> None:
        pass

    def describe(self) -> dict:
        return {}


class Handshakes(RuleBasedStateMachine):
    def __init__(self) -> None:
        super().__init__()
        self.stub = PixhawkStub(Vehicle(), position_source="vision")
        self.cap = _CaptureLink()
        self.lk = self.stub.add_link(self.cap, "companion")
        self.loop = EventLoop(mode="lockstep")
        self.stub.attach(self.loop)
        self.client = M.MAVLink(None, 245, 190)
        self.acks_expected = 0

    def _deliver(self, msg: M.MAVLink_message) -> None:
        self.stub.on_bytes(self.lk, msg.pack(self.client), self.loop.clock.now)

    @rule(cmd=st.sampled_from([400, 176, 21, 22, 511, 512, 420, 31000]),
          p1=st.sampled_from([0.0, 1.0, 129.0, 6.0, 245.0]),
          p2=st.sampled_from([0.0, 6.0, 4.0, 21196.0, 1e6, math.nan]),
          p3=st.sampled_from([0.0, 3.0, 6.0]))
    def command(self, cmd: int, p1: float, p2: float, p3: float) -> None:
        before = len([m for m in self.cap.msgs if m.get_type() == "COMMAND_ACK"])
        offboard_ok = self.stub.offboard_signal_fresh(self.loop.clock.now)
        position_ok = self.stub.estimator.position_valid(self.loop.clock.now)
        self._deliver(self.client.command_long_encode(1, 1, cmd, 0, p1, p2, p3, 0, 0, 0, 0))
        acks = [m for m in self.cap.msgs if m.get_type() == "COMMAND_ACK"][before:]
        assert len(acks) == 1 and acks[0].command == cmd
        if cmd == 176 and p2 == 6.0 and acks[0].result == M.MAV_RESULT_ACCEPTED:
            assert offboard_ok
        if cmd == 400 and p1 == 1.0 and p2 != 21196.0 and not position_ok:
            assert acks[0].result == M.MAV_RESULT_TEMPORARILY_REJECTED

    @rule(mask=st.sampled_from([2335, 2552, 2503, 3135, 2048]))
    def setpoint(self, mask: int) -> None:
        self._deliver(self.client.set_position_target_local_ned_encode(
            0, 1, 1, M.MAV_FRAME_LOCAL_NED, mask, 0, 0, -1, 0, 0, -0.2, 0.1, 0, 0, 0, 0))

    @rule()
    def vision(self) -> None:
        p, yaw = self.stub.true_ned()
        self._deliver(self.client.vision_position_estimate_encode(0, *p, 0, 0, yaw))

    @rule(dt=st.sampled_from([0.05, 0.3, 1.2]))
    def wait(self, dt: float) -> None:
        self.loop.run(until=self.loop.clock.now + dt)

    @invariant()
    def offboard_needs_a_fresh_signal(self) -> None:
        if self.stub.mode_name() == "OFFBOARD":
            last = self.stub.last_setpoint_t
            # The failsafe acts on the next physics step after the signal goes stale.
            assert last is not None and self.loop.clock.now <= last + 1.0 + 0.005

    @invariant()
    def heartbeat_tells_the_truth(self) -> None:
        hb = self.stub.heartbeat_message(self.lk)
        assert bool(hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED) == self.stub.armed
        assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        assert self.stub.counters.handler_errors == 0, self.stub.last_handler_error

    def teardown(self) -> None:
        self.loop.close()


Handshakes.TestCase.settings = settings(max_examples=60, stateful_step_count=25, deadline=None)
TestHandshakes = Handshakes.TestCase

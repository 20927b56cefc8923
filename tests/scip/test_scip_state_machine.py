"""Random command sequences through a real pty against a model of the device (STYLE: Hypothesis
stateful testing). After every reply: well formed (echo, status sum, payload sums, empty line)
and the device's state matches the model. The device must never crash.

Counted streams run on by themselves in real time, so whatever depends on whether one has ended
yet (laser state, BM, GD) first reads the stream to its end.

How many scans arrive before a reply depends on the machine's speed, so the model's `stream` may
end during any reply. What Hypothesis may choose must not depend on that (a replayed example
would draw differently: FlakyStrategyDefinition), so the precondition of `read_scans` reads
`stream_open`, which only the client's own commands change.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, precondition, rule
from scip_helpers import Client, LoopThread

from emulators.loop import EventLoop, SimClock
from emulators.scip import ScipDevice
from emulators.scip.codec import Reply, parse_reply
from emulators.scip.commands import PARAM_LEN, TM_MODE_COMMANDS

TERMINATORS = st.sampled_from([b"\n", b"\r", b"\r\n", b"\n\0"])
PARAM_CHARS = st.sampled_from(list(b"0123456789abXYZ .@"))
UNKNOWN = st.sampled_from([b"XX", b"AB", b"ND", b"DB", b"RB", b"SC", b"V1", b"ZZ"])
STEPS = st.tuples(st.integers(0, 700), st.integers(0, 10)).map(lambda p: (p[0], p[0] + p[1]))


class ScipMachine(RuleBasedStateMachine):
    model_name = "UTM-30LX"

    def __init__(self) -> None:
        super().__init__()
        self.tmp = tempfile.TemporaryDirectory()
        clock = SimClock()
        loop = EventLoop(clock, mode="realtime")
        self.dev = ScipDevice(self.model_name, clock, link=Path(self.tmp.name) / "tty", instant=True)
        loop.add(self.dev)
        self.runner = LoopThread(loop).start()
        self.client = Client(self.dev.port.path)
        # The model.
        self.version = "1.1" if self.dev.model.starts_scip11 else "2.0"
        self.laser = False
        self.time_adjust = False
        self.bitrate = self.dev.model.default_bitrate
        self.hs = False
        self.stream: dict | None = None  # {"cmd": bytes, "count": int, "remaining": int}
        # A stream was acknowledged and not since stopped or read to its end by the client.
        self.stream_open = False

    def teardown(self) -> None:
        try:
            self.client.close()
            self.runner.stop()
        finally:
            self.dev.close()
            self.runner.loop.close()
            self.tmp.cleanup()

    # --- reading ------------------------------------------------------------------------------

    def _scan(self, r: Reply) -> None:
        """Check a streamed scan message against the model's stream and count it down."""
        s = self.stream
        assert s is not None, f"scan message {r.echo!r} with no stream running"
        assert r.status == b"99" and r.echo[:13] == s["cmd"][:13], r
        if s["count"]:
            s["remaining"] -= 1
            assert r.echo[13:15] == b"%02d" % s["remaining"]
            if s["remaining"] == 0:
                self.stream = None
                self.laser = False
        else:
            assert r.echo[13:15] == b"00"
        assert len(r.lines) >= 1 and len(r.lines[0]) == 4

    def _reply(self, line: bytes, term: bytes) -> Reply:
        self.client.send(line + term)
        while True:
            raw = self.client.read_message()
            if self.version == "1.1":
                assert raw == line + b"\n" + (b"0" if line == b"SCIP2.0" else b"E") + b"\n\n"
                return Reply(line, raw.split(b"\n")[1])
            r = parse_reply(raw)
            if r.echo == line:
                return r
            self._scan(r)

    def _finish_stream(self) -> None:
        while self.stream is not None and self.stream["count"]:
            self._scan(parse_reply(self.client.read_message()))
        self.stream_open = self.stream is not None  # only an unlimited stream is still running

    # --- rules ------------------------------------------------------------------------------------

    @rule(term=TERMINATORS)
    def scip2(self, term: bytes) -> None:
        r = self._reply(b"SCIP2.0", term)
        if self.version == "1.1":
            self.version = "2.0"
        else:
            assert r.status == b"0E"

    @rule(cmd=st.sampled_from([b"VV", b"PP", b"II", b"CR00", b"TM1"]), term=TERMINATORS)
    def query(self, cmd: bytes, term: bytes) -> None:
        r = self._reply(cmd, term)
        if self.version == "1.1":
            return
        if cmd == b"TM1":
            assert r.status == (b"00" if self.time_adjust else b"04")
            if self.time_adjust:
                assert len(r.lines) == 1
        elif cmd == b"CR00":
            # UTM: not compatible (04T); URG: already at the default speed (03S).
            want = b"03" if self.dev.model.cr_supported else b"04"
            assert r.status == (b"0E" if self.time_adjust else want)
        else:
            assert r.status == b"00" and len(r.lines) == {b"VV": 5, b"PP": 8, b"II": 7}[cmd]

    @rule(cmd=st.sampled_from([b"BM", b"GD", b"GS0540058003"]), term=TERMINATORS)
    def laser_dependent(self, cmd: bytes, term: bytes) -> None:
        m = self.dev.model
        if cmd == b"GD":
            cmd = b"GD%04d%04d01" % (m.amin, m.amax)
        self._finish_stream()
        r = self._reply(cmd, term)
        if self.version == "1.1":
            return
        if self.time_adjust:
            assert r.status == b"0E"
        elif cmd == b"BM":
            assert r.status == (b"02" if self.laser else b"00")
            self.laser = True
        else:
            assert r.status == (b"00" if self.laser else b"10")
            if self.laser:
                n = m.amax - m.amin + 1 if cmd[1:2] == b"D" else 14
                assert len(r.data(3 if cmd[1:2] == b"D" else 2)) == n

    @rule(cmd=st.sampled_from([b"QT", b"RS", b"TM0", b"TM2"]), term=TERMINATORS)
    def control(self, cmd: bytes, term: bytes) -> None:
        r = self._reply(cmd, term)
        if self.version == "1.1":
            return
        if self.time_adjust and cmd[:2] not in (b"RS", b"TM"):
            assert r.status == b"0E"
            return
        if cmd in (b"QT", b"RS"):
            assert r.status == b"00"
            self.stream, self.laser, self.stream_open = None, False, False
            if cmd == b"RS":
                self.bitrate = self.dev.model.default_bitrate
        elif cmd == b"TM0":
            assert r.status == (b"02" if self.time_adjust else b"00")
            if not self.time_adjust:
                self.stream, self.laser, self.time_adjust = None, False, True
                self.stream_open = False
        else:
            assert r.status == (b"00" if self.time_adjust else b"03")
            self.time_adjust = False

    @rule(rate=st.sampled_from([57600, 115200, 250000]), hs=st.booleans(), term=TERMINATORS)
    def settings(self, rate: int, hs: bool, term: bytes) -> None:
        r = self._reply(b"SS%06d" % rate, term)
        if self.version == "2.0":
            if self.time_adjust:
                assert r.status == b"0E"
            elif rate == self.bitrate:
                assert r.status == b"03"
            elif rate not in self.dev.model.bitrates:
                assert r.status == b"04"
            else:
                assert r.status == b"00"
                self.bitrate = rate
        r = self._reply(b"HS%d" % hs, term)
        if self.version == "2.0":
            if self.time_adjust:
                assert r.status == b"0E"
            elif not self.dev.model.hs_supported:
                assert r.status == b"03"
            else:
                assert r.status == (b"02" if hs == self.hs else b"00")
                self.hs = hs

    @rule(
        kind=st.sampled_from(b"DSE"),
        steps=STEPS,
        cluster=st.integers(0, 3),
        skip=st.integers(0, 1),
        count=st.sampled_from([0, 1, 2, 3]),
        tag=st.sampled_from([b"", b";t1"]),
        term=TERMINATORS,
    )
    def start_stream(self, kind, steps, cluster, skip, count, tag, term) -> None:
        cmd = b"M%c%04d%04d%02d%d%02d" % (kind, steps[0], steps[1], cluster, skip, count) + tag
        r = self._reply(cmd, term)
        if self.version == "1.1":
            return
        if self.time_adjust or "M" + chr(kind) not in self.dev.model.commands:
            assert r.status == b"0E"
            return
        assert r.status == b"00" and r.lines == []
        self.stream = {"cmd": cmd, "count": count, "remaining": count}
        self.laser = True
        self.stream_open = True

    @precondition(lambda self: self.stream_open)
    @rule(n=st.integers(1, 3))
    def read_scans(self, n: int) -> None:
        for _ in range(n):
            if self.stream is None:
                return
            self._scan(parse_reply(self.client.read_message()))

    @rule(
        sym=st.sampled_from(sorted(PARAM_LEN)) | UNKNOWN.map(bytes.decode),
        params=st.lists(PARAM_CHARS, max_size=16).map(bytes),
        term=TERMINATORS,
    )
    def malformed(self, sym: str, params: bytes, term: bytes) -> None:
        if sym in PARAM_LEN and len(params) == PARAM_LEN[sym]:
            params += b"0"  # one character too many: never a valid command
        line = sym.encode() + params
        r = self._reply(line, term)
        if self.version == "1.1":
            return
        if sym not in self.dev.model.commands:
            want = b"0E"
        elif self.time_adjust and sym not in TM_MODE_COMMANDS:
            want = b"0E"
        else:
            want = b"0C" if len(params) < PARAM_LEN[sym] else b"0D"
        assert r.status == want and r.lines == []

    @rule(tag=st.sampled_from([b";" + b"a" * 17, b";a-b", b";\x7f"]), term=TERMINATORS)
    def bad_tag(self, tag: bytes, term: bytes) -> None:
        r = self._reply(b"VV" + tag, term)
        if self.version == "2.0":
            assert r.status == (b"0G" if len(tag) > 17 else b"0H")

    @rule()
    def empty_line(self) -> None:
        self.client.send(b"\n")  # ignored: nothing comes back (checked by the next reply)

    @rule()
    def reconnect(self) -> None:
        self.client.close()
        # The device must see the hang-up before the next client opens, or there was none.
        self.runner.wait_for(lambda: not self.dev.port.connected)
        self.client = Client(self.dev.port.path)
        self.stream, self.laser, self.stream_open = None, False, False

    # --- invariants -------------------------------------------------------------------------------

    @invariant()
    def state_matches(self) -> None:
        dev = self.dev
        got = self.runner.call(
            lambda: (dev.scip_version, dev.time_adjust, dev.bitrate, dev.high_sensitivity,
                     dev.streaming, dev.laser_on)
        )
        assert got[:4] == (self.version, self.time_adjust, self.bitrate, self.hs)
        if self.stream is None:
            assert got[4:] == (False, self.laser)
        elif self.stream["count"] == 0:
            assert got[4:] == (True, True)


class UrgMachine(ScipMachine):
    model_name = "URG-04LX"


ScipMachine.TestCase.settings = settings(
    max_examples=80, stateful_step_count=30, deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
UrgMachine.TestCase.settings = settings(
    max_examples=25, stateful_step_count=25, deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
TestScipMachine = ScipMachine.TestCase
TestUrgMachine = UrgMachine.TestCase

"""What the lockstep rig switches on for speed changes nothing a client or the recording sees:
deferred pty output (one write per port per loop iteration) and the plant's steps run in one
iteration while nothing else is due."""

import time

import serial

from emulators.batch import OutputBatch
from emulators.loop import EventLoop, LoopDevice, Periodic
from emulators.pty import PtyPort


def _wait(loop: EventLoop, cond, wall_s: float = 2.0) -> None:
    deadline = time.monotonic() + wall_s
    while not cond():
        assert time.monotonic() < deadline, "condition not reached"
        loop.run_once()


def test_deferred_output_goes_out_at_the_end_of_the_iteration_in_order(tmp_path):
    taps: list[tuple[str, bytes, float]] = []
    port = PtyPort(tmp_path / "tty0", tap=lambda d, b, t: taps.append((d, b, t)))
    batch = OutputBatch()
    port.batch = batch
    loop = EventLoop(mode="lockstep")
    loop.add(port)
    loop.add_flush(batch.flush)
    with serial.Serial(port.path, 115200, timeout=1) as s:
        _wait(loop, lambda: port.connected)
        assert port.write(b"one,", 1.0) and port.write(b"two,", 1.0) and port.write(b"three", 2.0)
        assert port.tx_bytes == 0 and not taps  # nothing has gone out yet
        loop.run_once()
        assert s.read(13) == b"one,two,three"
        # One tap per instant, with its own time: what the wire carried, in order.
        assert taps == [("tx", b"one,two,", 1.0), ("tx", b"three", 2.0)]
        assert port.tx_bytes == 13
        port.write(b"last", 3.0)
    port.close()  # closing sends what was written before it
    assert taps[-1] == ("tx", b"last", 3.0)


def test_the_frame_port_goes_out_after_the_other_ports_of_its_iteration(tmp_path):
    """A navigator takes in what the other links hold once a horizontal scan is complete: a
    message given to another port at the scan's instant, after the scan, must still be written
    before it (otherwise the navigator sees it or not as its reading races the harness's
    writes: fault_malformed_scan flown six times under load gave two different flights)."""
    order: list[str] = []
    scan = PtyPort(tmp_path / "ttyH", tap=lambda d, b, t: order.append("scan"))
    telemetry = PtyPort(tmp_path / "ttyM", tap=lambda d, b, t: order.append("telemetry"))
    batch = OutputBatch(last=scan)
    loop = EventLoop(mode="lockstep")
    for port in (scan, telemetry):
        port.batch = batch
        loop.add(port)
    loop.add_flush(batch.flush)
    with serial.Serial(scan.path, 115200, timeout=1) as h, \
            serial.Serial(telemetry.path, 115200, timeout=1) as m:
        _wait(loop, lambda: scan.connected and telemetry.connected)
        assert scan.write(b"scan", 1.0) and telemetry.write(b"attitude", 1.0)
        loop.run_once()
        assert order == ["telemetry", "scan"]
        assert h.read(4) == b"scan" and m.read(8) == b"attitude"
    scan.close()
    telemetry.close()


class _Steps(LoopDevice):
    """A fixed-step device that logs each instant it runs at (like the plant)."""

    def __init__(self, dt: float, log: list) -> None:
        self.dt, self.n, self.log = dt, 0, log

    def next_event_time(self) -> float:
        return (self.n + 1) * self.dt

    def advance(self, now: float) -> None:
        while self.next_event_time() <= now + 1e-9:
            self.n += 1
            self.log.append(("step", self.n * self.dt))


def _fly(batched: bool, stop_at: float | None = None) -> tuple[list, int]:
    log: list = []
    loop = EventLoop(mode="lockstep")
    steps = _Steps(0.004, log)
    loop.add(steps)
    loop.add(Periodic(0.01, lambda t: log.append(("tick", t))))
    if batched:
        loop.batch_while_alone(steps, lambda: stop_at is None or loop.clock.now < stop_at)
    seen = []
    while loop.clock.now < 0.5:
        loop.run_once()
        seen.append(loop.clock.now)
    # A batch may run past where the caller stops looking (`batch_while_alone`): compare the
    # instants both runs reached.
    return [e for e in log if e[1] < 0.5 - 1e-9], len(seen)


def test_batched_steps_dispatch_the_same_instants_in_the_same_order():
    plain, n_plain = _fly(False)
    batched, n_batched = _fly(True)
    assert batched == plain
    assert n_batched < n_plain  # fewer iterations: the steps between ticks ran in one


def test_a_batch_ends_where_the_guard_says_someone_would_look():
    plain, _ = _fly(False)
    batched, _ = _fly(True, stop_at=0.1)
    assert batched == plain


def _fly_two(batched: bool) -> tuple[list, int]:
    """The plant's steps and a stream batched together; a scanner-like tick outside the batch."""
    log: list = []
    loop = EventLoop(mode="lockstep")
    steps = _Steps(0.004, log)
    stream = Periodic(0.01, lambda t: log.append(("stream", t)))
    loop.add(steps)
    loop.add(stream)
    loop.add(Periodic(0.025, lambda t: log.append(("scan", t))))
    if batched:
        loop.batch_while_alone((steps, stream), lambda: True)
    n = 0
    while loop.clock.now < 0.5:
        loop.run_once()
        n += 1
    return [e for e in log if e[1] < 0.5 - 1e-9], n


def test_several_devices_batch_together_and_stop_for_the_others():
    plain, n_plain = _fly_two(False)
    batched, n_batched = _fly_two(True)
    assert batched == plain
    # One iteration per outsider's tick (plus the first): the steps and the stream between ran
    # in the batch after it.
    assert n_batched <= len([e for e in plain if e[0] == "scan"]) + 2 < n_plain


def test_a_batch_hands_its_horizon_ahead_once_and_forgets_it_at_its_end():
    """`ahead(horizon)` as a batch's first instant runs, with the first event outside it (the
    tick), and `ahead(None)` when it ends; a batch that runs no instant plans nothing."""
    log: list = []
    calls: list = []
    loop = EventLoop(mode="lockstep")
    steps = _Steps(0.004, log)
    loop.add(steps)
    loop.add(Periodic(0.025, lambda t: log.append(("scan", t))))
    open_batch = [True]
    loop.batch_while_alone(steps, lambda: open_batch[0], ahead=calls.append)
    loop.run_once()  # t=0: the tick; the batch runs the steps up to the next one
    assert calls == [0.025, None]
    assert [e for e in log if e[0] == "step"][-1][1] < 0.025
    open_batch[0] = False  # someone would look: no instant in a batch, nothing planned
    calls.clear()
    loop.run_once()
    assert calls == [None]


class _RunningSteps(_Steps):
    """Steps that take stretches of themselves in one call (a `Runner`), except every 7th,
    which only `advance` takes (as the plant's steps not computed ahead)."""

    def __init__(self, dt: float, log: list) -> None:
        super().__init__(dt, log)
        self.runs: list[int] = []
        self.last_run = 0.0  # the latest step taken by `run_before`

    def run_before(self, limit: float) -> tuple[int, float]:
        taken, last = 0, float("nan")
        while (t := self.next_event_time()) < limit and (self.n + 1) % 7:
            self.advance(t)
            taken, last = taken + 1, t
        if taken:
            self.runs.append(taken)
            self.last_run = last
        return taken, last


def _fly_runner(runner: bool, stop_at: float = 1.0) -> tuple[list, _RunningSteps, int]:
    """The plant's steps and a stream batched, a tick outside; with `runner`, the steps take
    their stretches alone in one call, before `stop_at`, where the guard closes the batch."""
    log: list = []
    loop = EventLoop(mode="lockstep")
    steps = _RunningSteps(0.004, log)
    stream = Periodic(0.0135, lambda t: log.append(("stream", t)))
    loop.add(steps)
    loop.add(stream)
    loop.add(Periodic(0.05, lambda t: log.append(("tick", t))))
    loop.batch_while_alone((steps, stream), lambda: loop.clock.now < stop_at,
                           runner=steps if runner else None,
                           horizon=(lambda: stop_at) if runner else None)
    while loop.clock.now < 0.5:
        loop.run_once()
    return [e for e in log if e[1] < 0.5 - 1e-9], steps, loop.stats.events


def test_a_runner_takes_its_stretches_in_one_call_and_the_same_instants():
    plain, without, events = _fly_runner(False)
    ran, steps, events_ran = _fly_runner(True)
    assert ran == plain and not without.runs
    assert max(steps.runs) >= 2  # stretches of several steps between the stream's and tick's events
    assert events_ran == events  # each step taken still counts as an instant


def test_a_runner_stops_before_the_horizon():
    # Steps at 0.204, 0.208, 0.212 lie between the stream's events at 0.2025 and 0.216.
    plain, _, _ = _fly_runner(False, stop_at=0.206)
    ran, steps, _ = _fly_runner(True, stop_at=0.206)
    assert ran == plain
    assert steps.last_run == 51 * 0.004  # past the horizon, each instant is an iteration of its own

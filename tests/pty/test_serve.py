"""`emulators.serve`: a signal ends the loop, the closers run in order, the handlers come back."""

import os
import signal

import pytest

from emulators.loop import EventLoop, Periodic
from emulators.serve import StopSignals, serve


def _loop_that_signals(sig: int, at_tick: int) -> tuple[EventLoop, list[float]]:
    loop = EventLoop(mode="lockstep")
    ticks: list[float] = []

    def tick(t: float) -> None:
        ticks.append(t)
        if len(ticks) == at_tick:
            os.kill(os.getpid(), sig)  # delivered before the loop asks stop() again

    loop.add(Periodic(0.1, tick))
    return loop, ticks


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_the_loop_and_the_closers_run_in_order(sig):
    before = signal.getsignal(sig)
    loop, ticks = _loop_that_signals(sig, 3)
    closed: list[str] = []
    serve(loop, [lambda: closed.append("dev"), lambda: closed.append("loop")],
          ready=lambda: closed.append("ready"))
    assert ticks == pytest.approx([0.0, 0.1, 0.2])
    assert closed == ["ready", "dev", "loop"]
    assert signal.getsignal(sig) is before


def test_closers_run_when_ready_fails():
    loop, _ = _loop_that_signals(signal.SIGTERM, 1)
    closed: list[str] = []

    def ready() -> None:
        raise RuntimeError("no stdout")

    with pytest.raises(RuntimeError):
        serve(loop, [lambda: closed.append("dev")], ready=ready)
    assert closed == ["dev"]


def test_a_signal_before_serving_is_kept():
    # Entered before the devices are built: a signal then ends the run at once, with cleanup.
    loop, ticks = _loop_that_signals(signal.SIGTERM, 10**6)
    closed: list[str] = []
    with StopSignals() as stop:
        os.kill(os.getpid(), signal.SIGINT)
        assert stop() and stop.received == signal.SIGINT
        serve(loop, [lambda: closed.append("dev")], stop=stop)
    assert ticks == [] and closed == ["dev"]

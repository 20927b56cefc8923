"""`emulators.timeline` and `emulators.loop.LoopDevice`: the scheduler every timed fault uses."""

import pytest

from emulators.loop import EventLoop, LoopDevice
from emulators.timeline import Timeline, TimelineDevice


def test_fires_in_time_then_insertion_order():
    tl = Timeline()
    got: list[tuple[str, float]] = []
    for t, name in ((2.0, "c"), (1.0, "a"), (2.0, "d"), (1.0, "b")):
        tl.at(t, lambda t, name=name: got.append((name, t)), name)
    assert tl.pending() == [(1.0, "a"), (1.0, "b"), (2.0, "c"), (2.0, "d")]
    assert tl.run_due(1.5) == 2
    assert got == [("a", 1.0), ("b", 1.0)] and tl.next_time() == 2.0
    assert tl.run_due(2.0) == 2 and [n for n, _ in got] == ["a", "b", "c", "d"]
    assert len(tl) == 0 and tl.next_time() is None


@pytest.mark.parametrize(("tolerance", "fires"), [(1e-9, True), (1e-12, False)])
def test_tolerance_decides_what_is_due(tolerance, fires):
    tl = Timeline(tolerance)
    tl.at(1.0 + 1e-10, lambda t: None)
    assert tl.run_due(1.0) == int(fires)


@pytest.mark.parametrize(("stamp", "seen"), [("due", 1.0 + 5e-10), ("now", 1.0)])
def test_stamp_is_the_due_time_or_the_run_time(stamp, seen):
    tl = Timeline(1e-9, stamp=stamp)
    got: list[float] = []
    tl.at(1.0 + 5e-10, got.append)
    tl.run_due(1.0)
    assert got == [seen]


def test_an_action_scheduled_while_firing_fires_if_due():
    tl = Timeline()
    got: list[str] = []
    tl.at(1.0, lambda t: (got.append("first"), tl.at(t, lambda t: got.append("then"))))
    tl.at(1.0, lambda t: got.append("second"))
    tl.run_due(1.0)
    assert got == ["first", "second", "then"]


def test_bad_stamp_is_refused():
    with pytest.raises(ValueError, match="stamp"):
        Timeline(stamp="wall")  # type: ignore[arg-type]


def test_timeline_device_runs_on_the_loop():
    loop = EventLoop(mode="lockstep")
    tl = Timeline(stamp="now")
    got: list[float] = []
    for t in (0.5, 0.25, 1.0):
        tl.at(t, got.append)
    loop.add(TimelineDevice(tl))
    loop.run(stop=lambda: len(tl) == 0)
    assert got == [0.25, 0.5, 1.0] and loop.clock.now == 1.0


def test_loop_device_defaults_do_nothing():
    d = LoopDevice()
    assert d.next_event_time() is None and d.selector_events() == []
    d.advance(1.0)
    d.on_ready(3, 1, 1.0)
    d.poll_connection(1.0)

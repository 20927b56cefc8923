"""Fixtures for the SCIP tests (helpers in scip_helpers.py)."""

from __future__ import annotations

import pytest
from scip_helpers import Client, LoopThread, Offline

from emulators.emitter import pace
from emulators.loop import EventLoop, SimClock
from emulators.scip import ScipDevice


@pytest.fixture
def scip(tmp_path):
    """`scip(model, instant=True, mode="realtime", paced=False, **device_kwargs) -> (device,
    LoopThread)`; `paced`: its output through an emitter, as the realtime rig has it."""
    made: list[tuple[ScipDevice, LoopThread]] = []
    emitters: list = []

    def make(model: str = "UTM-30LX", *, instant: bool = True, mode: str = "realtime",
             speed: float = 1.0, paced: bool = False, **kw):
        clock = SimClock()
        loop = EventLoop(clock, mode=mode, speed=speed)
        dev = ScipDevice(model, clock, link=tmp_path / f"ttyACM{len(made)}", instant=instant, **kw)
        loop.add(dev)
        if paced:
            emitters.append(pace(loop, [dev.port]))
        runner = LoopThread(loop).start()
        made.append((dev, runner))
        return dev, runner

    yield make
    errors = []
    for dev, runner in made:
        try:
            runner.stop()
        except BaseException as e:
            errors.append(e)
        dev.close()
        runner.loop.close()
    for emitter in emitters:
        emitter.stop()
    assert not errors, f"device loop crashed: {errors!r}"


@pytest.fixture
def client():
    """`client(path) -> Client`, closed at teardown."""
    opened: list[Client] = []

    def make(path: str, timeout: float = 1.0) -> Client:
        c = Client(str(path), timeout)
        opened.append(c)
        return c

    yield make
    for c in opened:
        c.close()


@pytest.fixture
def offline():
    made: list[Offline] = []

    def make(model: str = "UTM-30LX", **kw) -> Offline:
        o = Offline(model, **kw)
        made.append(o)
        return o

    yield make
    for o in made:
        o.close()


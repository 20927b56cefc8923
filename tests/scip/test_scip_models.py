"""Model tables as data: a custom model from a PP table, and the built-in default room."""

import numpy as np
import pytest

from emulators.loop import EventLoop, SimClock
from emulators.scip import ScipDevice
from emulators.scip.codec import parse_reply
from emulators.scip.models import MODELS, UTM_30LX, ScannerModel, model_named
from emulators.scip.room import DefaultRoom


def test_named_models():
    assert set(MODELS) == {"UTM-30LX", "URG-04LX", "URG-04LX-UG01", "UTM-30LX-EW", "UST-10LX"}
    assert model_named("UTM-30LX").period_s == pytest.approx(0.025)
    assert model_named("URG-04LX").period_s == pytest.approx(0.1)
    with pytest.raises(ValueError, match="LMS200"):
        model_named("LMS200")


def test_custom_model_from_a_pp_table(offline):
    # The UXM-30LX-E's PP (docs/SCIP.md 3.5) on top of the UTM-30LX's behaviour.
    pp = {"MODL": "UXM-30LX-E", "DMIN": "100", "DMAX": "100000", "ARES": "1440", "AMIN": "0",
          "AMAX": "760", "AFRT": "380", "SCAN": "1200"}
    m = ScannerModel.from_pp(pp, base=UTM_30LX)
    assert m.period_s == pytest.approx(0.05) and m.last_step == 760
    o = offline(m)
    r = parse_reply(o.ask(b"PP"))
    assert r.info() == pp
    assert b"\nDMIN:100;c\n" in o.ask(b"PP") and b"\nDMAX:100000;5\n" in o.ask(b"PP")
    o.ask(b"MD0000076001001")
    (t, raw), = o.run(until=0.2)
    assert t == pytest.approx(0.05) and len(parse_reply(raw).data(3)) == 761


def test_default_room_ranges():
    room = DefaultRoom((4.0, 4.0, 0.0))
    angles = np.array([0.0, np.pi / 2, np.pi, -np.pi / 2])
    r, weak = room.cast(np.zeros(4), angles)
    assert r == pytest.approx([6.0, 4.0, 4.0, 4.0]) and not weak.any()
    # A box: from (7, 3) looking north, the box 6.5-7.5 x 5-6 is 2 m away.
    r, _ = DefaultRoom((7.0, 3.0, np.pi / 2)).cast(np.zeros(1), np.zeros(1))
    assert r == pytest.approx([2.0])


def test_default_room_moving_pose_bends_the_scan():
    room = DefaultRoom(pose_at=lambda t: np.stack([4 + t, np.full_like(t, 4.0), 0 * t], axis=1))
    r, _ = room.cast(np.array([0.0, 1.0]), np.zeros(2))
    assert r == pytest.approx([6.0, 5.0])


def test_lockstep_hold_after_each_scan():
    # The harness's use: after a scan is written, simulated time stands still until released.
    clock = SimClock()
    loop = EventLoop(clock, mode="lockstep")
    released = {"ok": False}
    dev = ScipDevice("UTM-30LX", clock, instant=True, sink=lambda d, t: None,
                     on_scan_written=lambda d, t: loop.hold(lambda: released["ok"], 5.0, "scan"))
    loop.add(dev)
    try:
        dev.feed(b"MD0000108001000\n")
        loop.run(stop=lambda: dev.scans_sent == 1)
        for _ in range(20):
            loop.run_once()
        assert loop.holding and clock.now == pytest.approx(0.025) and dev.scans_sent == 1
        released["ok"] = True
        loop.run(stop=lambda: dev.scans_sent == 2)
        assert clock.now == pytest.approx(0.05) and loop.stats.stalls == 0
    finally:
        dev.close()
        loop.close()

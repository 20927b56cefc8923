"""The rig paces its devices in the realtime modes only, and leaves no emitter thread behind."""

from __future__ import annotations

import threading

import pytest

from harness.fixtures import REPO, find_scenario
from harness.record import Recorder
from harness.rig import Rig


def emitter_threads() -> int:
    return sum(t.name == "emitter" for t in threading.enumerate())


@pytest.mark.parametrize("mode", ["lockstep", "realtime", "accelerated"])
def test_the_rig_paces_every_pty_in_realtime_modes_only(tmp_path, mode):
    sc = find_scenario(REPO / "tests" / "e2e" / "data" / "hop.toml")
    rec = Recorder(tmp_path / "run.mcap")
    before = emitter_threads()
    rig = Rig(sc, seed=1, mode=mode, speed=2.0, link_dir=tmp_path, recorder=rec,
              stall_timeout_s=1.0)
    try:
        ports = rig.paced_ports
        assert len(ports) == 3  # both scanners and the autopilot link
        if mode == "lockstep":
            assert rig.emitter is None and rig.loop.lead_s == 0.0
            assert all(p.emitter is None for p in ports)
        else:
            assert rig.emitter is not None and rig.emitter.running and rig.loop.lead_s > 0
            assert all(p.emitter is rig.emitter for p in ports)
            assert emitter_threads() == before + 1
    finally:
        rig.close()
        rec.finish()
    assert emitter_threads() == before

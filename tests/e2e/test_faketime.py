"""Accelerated runs of a navigator that reads the wall clock: under libfaketime its clock runs at
the loop's speed."""

import shutil
import sys
from pathlib import Path

import pytest

from harness.errors import UsageError
from harness.fixtures import find_scenario
from harness.run import RunOptions, run_scenario

HOP = Path(__file__).parent / "data" / "hop.toml"
pytestmark = pytest.mark.skipif(shutil.which("faketime") is None, reason="faketime not installed")


def test_navigator_clock_runs_at_the_loop_speed(tmp_path):
    # The navigator sleeps 2 s of its own clock and reports how long that was on the real one.
    nav = tmp_path / "clock.py"
    nav.write_text(
        "import os, sys, time\n"
        "up = lambda: float(open('/proc/uptime').read().split()[0])  # the kernel's, not faked\n"
        "t0 = time.monotonic(); r0 = up()\n"
        "time.sleep(2.0)\n"
        "open(sys.argv[1], 'w').write(f'{time.monotonic() - t0} {up() - r0}')\n"
        "sys.exit(5)\n"
    )
    out = tmp_path / "clock.txt"
    res = run_scenario(find_scenario(HOP), RunOptions(nav=f"{sys.executable} {nav} {out}", mode="accelerated",
                                                     speed=8.0, faketime=True, out=tmp_path / "run", quiet=True))
    assert res.end_reason == "navigator exited with status 5"
    faked, real = (float(x) for x in out.read_text().split())
    assert faked == pytest.approx(2.0, abs=0.2)
    assert real < 1.0  # eight times faster: about 0.25 s of real time


def test_faketime_is_refused_in_lockstep(tmp_path):
    with pytest.raises(UsageError, match="not lockstep"):
        from harness.run import faketime_argv

        faketime_argv("lockstep", 1.0)

"""`hil preflight` on a clean checkout with the reference navigator: the acceptance battery a team
runs first must pass out of the box (every fixture, the fault runs it lists, a second seed)."""

import subprocess
import sys

import pytest

from harness.fixtures import ORTHONAV

pytestmark = [pytest.mark.e2e, pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built")]


def test_the_acceptance_battery_passes_with_the_reference_navigator(tmp_path):
    r = subprocess.run([sys.executable, "-m", "harness.cli", "preflight", "--out", str(tmp_path / "pf")],
                       capture_output=True, text=True, timeout=1200)
    print(r.stdout)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "preflight: PASS" in r.stdout

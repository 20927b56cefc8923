"""`hil fuzz` against a planted bug: a navigator that drops every waypoint after the second (a
mission buffer two entries long). The fuzz run must find it, shrink it to a smaller failing
scenario file that `hil run` fails on again (and the reference flies), and its example database
must replay it on the next run."""

from __future__ import annotations

import subprocess
import sys

import pytest

from harness.fixtures import DEFAULT_NAV, ORTHONAV
from harness.fuzz.search import FuzzRun

pytestmark = [pytest.mark.e2e, pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built")]

HIL = [sys.executable, "-m", "harness.cli"]
TRUNCATE = '''import os, sys
mission, kept = sys.argv[1], sys.argv[2]
head, *wps = open(mission).read().split("[[waypoint]]")
open(kept, "w").write(head + "".join("[[waypoint]]" + w for w in wps[:2]))
os.execv(sys.argv[3], sys.argv[3:])
'''


def _size(f) -> int:
    w = f.draw.world
    return len(w.walls) + len(w.boxes) + len(w.pillars) + len(f.draw.mission.waypoints)


@pytest.fixture(scope="module")
def planted(tmp_path_factory) -> str:
    script = tmp_path_factory.mktemp("planted") / "two_waypoints.py"
    script.write_text(TRUNCATE)
    kept = "{workdir}/two_waypoints.toml"
    return f"{sys.executable} {script} {{mission}} {kept} " + DEFAULT_NAV.replace("{mission}", kept)


def test_a_planted_bug_is_found_shrunk_replayed_by_hil_run_and_by_the_database(tmp_path, planted):
    out = tmp_path / "fuzz"
    # Seed 0's second flight has six waypoints (its first has one, which the bug cannot touch).
    res = FuzzRun(out=out, seed=0, budget=2, workers=2, nav=planted, shrink_flights=6, faults=False).run()
    first, shrunk = res.shrunk_from, res.shrunk
    assert first is not None and shrunk is not None, [(f.name, f.flight.failures) for f in res.flown]
    assert first.origin == "generated" and len(first.draw.mission.waypoints) > 2
    assert "must_complete" in {c for c, _ in shrunk.flight.failures}
    # Shrunk: another, smaller flight that still has the three waypoints the bug needs.
    assert shrunk.name != first.name and _size(shrunk) < _size(first)
    assert len(shrunk.draw.mission.waypoints) >= 3
    assert 0 < res.shrink_flights <= 6
    (path,) = res.written
    text = path.read_text()
    assert f"seed = {shrunk.draw.seed}" in text and "hil fuzz --seed 0: shrunk from " + first.name in text

    # `hil run` fails on the written file with the planted navigator, and the reference flies it.
    runs = [subprocess.Popen([*HIL, "run", str(path), "--quiet", "--out", str(tmp_path / name), *nav],
                             stdout=subprocess.PIPE, text=True)
            for name, nav in (("planted", ["--nav", planted]), ("reference", []))]
    (bad, _), (good, _) = [p.communicate(timeout=600) for p in runs]
    assert runs[0].returncode == 1 and "must_complete" in bad and "FAIL" in bad
    assert runs[1].returncode == 0, good

    # The next run replays the stored failure first, and fails on it.
    again = FuzzRun(out=out, seed=5, budget=0, workers=2, nav=planted, shrink_flights=0, faults=False).run()
    assert shrunk.name in {f.name for f in again.still_failing}
    assert {f.origin for f in again.flown} == {"replayed"}


def test_hil_fuzz_refuses_a_bad_budget(tmp_path):
    r = subprocess.run([*HIL, "fuzz", "--budget", "-1", "--out", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and "--budget -1: expected at least 0" in r.stderr

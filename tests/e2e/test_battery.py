"""The acceptance battery, flown once: `hil preflight` on a clean checkout with the reference
navigator must pass out of the box (every fixture, the whole fault catalogue, a second seed), and
each of its runs is then checked for what it must show on its own:

- every fixture passes its criteria and its golden comparison really ran (and a golden check
  can fail: a perturbed copy of one fails it);
- every fault kind has a scenario; each rides through within its bounds or fails safe where the
  fault is fatal, with every fault on the recording's timeline at its scheduled time.

The battery is the same lockstep flights these checks need (same scenario, seed and options, and
lockstep runs are byte-identical run to run), so they read its outputs instead of flying each
scenario a second time.
"""

import json
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from harness import golden
from harness.faults import CATALOGUE
from harness.fixtures import ORTHONAV, REPO, find_scenario
from harness.preflight import DEFAULT_BATTERY, load_battery
from harness.trajectory import Trajectory

FIXTURES = sorted(p.stem for p in (REPO / "fixtures" / "scenarios").glob("*.toml"))
FAULTS = sorted((REPO / "fixtures" / "scenarios" / "faults").glob("*.toml"))
pytestmark = [pytest.mark.e2e, pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built")]


@pytest.fixture(scope="module")
def battery(tmp_path_factory):
    """(the CLI's result, or None if it never ended, the directory of its runs). Every run has its
    own time limit, so the timeout only catches a hang; each check below then still reports on
    the runs that were written."""
    out = tmp_path_factory.mktemp("pf")
    try:
        r = subprocess.run([sys.executable, "-m", "harness.cli", "preflight", "--out", str(out)],
                           capture_output=True, text=True, timeout=3600)
    except subprocess.TimeoutExpired:
        return None, out
    print(r.stdout)
    return r, out


def run_dir(battery, scenario: str | Path, seed: int | None = None) -> Path:
    sc = find_scenario(scenario)
    d = battery[1] / f"{sc.name}-{sc.seed if seed is None else seed}"
    assert (d / "metrics.json").exists(), f"the battery has no run of {sc.name} (seed {seed})"
    return d


def test_the_acceptance_battery_passes_with_the_reference_navigator(battery):
    r, _ = battery
    assert r is not None, "hil preflight did not end within the hour"
    assert r.returncode == 0, r.stdout + r.stderr
    assert "preflight: PASS" in r.stdout


def test_the_battery_flies_every_fixture_and_every_fault_scenario():
    flown = {find_scenario(run["scenario"]).path.resolve() for run in load_battery(DEFAULT_BATTERY)}
    want = {find_scenario(name).path.resolve() for name in FIXTURES} | {p.resolve() for p in FAULTS}
    assert want <= flown


@pytest.mark.parametrize("name", FIXTURES)
def test_fixture_passes_and_matches_its_golden(name, battery):
    d = run_dir(battery, name)
    assert (golden.golden_dir(name) / "metrics.json").exists(), f"no golden for {name}: hil golden update {name} --why ..."
    criteria = {case.get("name") for case in ET.parse(d / "junit.xml").getroot().iter("testcase")}
    assert "golden_estimate_deviation_m" in criteria  # the golden comparison really ran
    run = json.loads((d / "metrics.json").read_text())
    assert run["passed"], (d / "report.md").read_text()


def test_a_perturbed_golden_fails_the_comparison(battery, tmp_path):
    out = run_dir(battery, "hall45")
    gold = tmp_path / "golden"
    shutil.copytree(golden.golden_dir("hall45"), gold)
    est = Trajectory.read_tum(gold / "estimate.tum")
    est.xyz[len(est) // 2:, 0] += 0.2  # the golden estimate moved 0.2 m half way through
    est.write_tum(gold / "estimate.tum")
    lines = {x.criterion: x for x in golden.compare(out, gold)}
    assert not lines["golden_estimate_deviation_m"].passed
    assert lines["golden_truth_deviation_m"].passed
    assert np.isclose(lines["golden_estimate_deviation_m"].measured, 0.2, atol=0.02)


def test_every_fault_kind_has_a_scenario():
    kinds = {f["kind"] for p in FAULTS for f in find_scenario(p).faults}
    missing = set(CATALOGUE) - kinds
    assert not missing, f"fault kinds without a scenario: {sorted(missing)}"


@pytest.mark.parametrize("path", FAULTS, ids=[p.stem for p in FAULTS])
def test_fault_scenario(path, battery):
    sc = find_scenario(path)
    d = run_dir(battery, path)
    assert json.loads((d / "metrics.json").read_text())["passed"], (d / "report.md").read_text()
    # The faults are on the recording's timeline, each at its scheduled time.
    with open(d / "run.mcap", "rb") as f:
        fired = [m.log_time / 1e9 for _s, _c, m in make_reader(f).iter_messages(topics=["/faults"])]
    assert fired == pytest.approx(sorted(f["at_s"] for f in sc.faults), abs=1e-6)

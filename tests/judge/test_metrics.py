"""Metrics and the verdict, on trajectories with known errors."""

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from harness import golden, metrics
from harness.judge import Evidence, judge
from harness.report import table, timing, write_junit, write_markdown, write_metrics
from harness.trajectory import Trajectory


def _traj(t, x, y, z=None, yaw=None) -> Trajectory:
    n = len(t)
    z = np.full(n, 1.0) if z is None else z
    yaw = np.zeros(n) if yaw is None else yaw
    return Trajectory(np.asarray(t, float), np.column_stack([x, y, z]), np.asarray(yaw, float))


finite = st.floats(min_value=-1e9, max_value=1e9, allow_nan=False)
bases = st.sampled_from([math.pi / 2, math.pi / 4, 90.0, 45.0, 1.0])


@given(finite, bases)
def test_paper_mod_range_and_congruence(a, b):
    r = float(metrics.paper_mod(a, b))
    assert -b / 2 < r <= b / 2
    k = (a - r) / b
    assert abs(k - round(k)) < 1e-6 * max(1.0, abs(k))


@given(finite, bases)
def test_paper_mod_is_idempotent_and_periodic(a, b):
    r = float(metrics.paper_mod(a, b))
    assert float(metrics.paper_mod(r, b)) == r
    if abs(a) < 1e6:
        assert abs(float(metrics.paper_mod(a + 3 * b, b)) - r) < 1e-6 or abs(abs(r) - b / 2) < 1e-6


def test_paper_mod_boundary_goes_to_plus_half():
    assert float(metrics.paper_mod(45.0, 90.0)) == 45.0
    assert float(metrics.paper_mod(-45.0, 90.0)) == 45.0
    assert float(metrics.paper_mod(-44.0, 90.0)) == -44.0


def test_ate_of_a_constant_offset_is_zero_after_origin_alignment():
    t = np.linspace(0, 10, 101)
    truth = _traj(t, t, np.zeros_like(t))
    est = _traj(t, t + 0.3, np.full_like(t, -0.4))
    rmse, mx = metrics.ate(truth, est, align_origin=False)
    assert abs(rmse - 0.5) < 1e-9 and abs(mx - 0.5) < 1e-9
    rmse, _ = metrics.ate(truth, est, align_origin=True)
    assert rmse < 1e-9


def test_aliasing_is_found_at_the_jump():
    t = np.linspace(0, 10, 401)
    err = np.where(t < 6.0, 0.01 * np.sin(t), math.pi / 2 + 0.01)
    a = metrics.find_aliasing(t, err, math.pi / 2)
    assert a is not None and a.multiple == 1 and abs(a.t - 6.0) < 0.03
    assert metrics.find_aliasing(t, 0.1 * np.sin(t), math.pi / 2) is None


def test_cross_track_to_a_polyline():
    poly = np.array([[0, 0, 1], [4, 0, 1], [4, 4, 1]], float)
    pts = np.array([[2, 0.5, 1], [4.3, 2, 1], [-1, 0, 1]], float)
    assert np.allclose(metrics.cross_track(pts, poly), [0.5, 0.3, 1.0])


def _evidence(offset: float = 0.0) -> Evidence:
    t = np.linspace(0, 20, 401)
    x = np.clip(t - 2, 0, 10)
    truth = _traj(t, x, np.zeros_like(t))
    est = _traj(t, x + offset * (t / 20), np.zeros_like(t))
    path = np.array([[0, 0, 0], [0, 0, 1], [10, 0, 1]], float)
    return Evidence(truth, est, path, math.pi / 2, landed=True, disarmed=True, sim_time_s=20)


CRITERIA = {"ate_rmse_m": 0.1, "heading_max_deg": 5, "must_land": True, "no_collision": True,
            "must_complete": True, "tracking_rmse_m": 0.2}


def test_judge_passes_a_good_flight_and_names_the_failed_criterion():
    good = judge(_evidence(0.0), CRITERIA)
    assert good.passed, table(good, "good")
    bad = judge(_evidence(1.0), CRITERIA)
    assert not bad.passed
    assert [x.criterion for x in bad.failures()] == ["ate_rmse_m"]
    assert "FAIL" in table(bad, "bad")


def test_report_files(tmp_path):
    v = judge(_evidence(1.0), CRITERIA)
    write_junit(tmp_path / "junit.xml", v, "office_loop", 20.0, 4.0)
    text = (tmp_path / "junit.xml").read_text()
    assert 'failures="1"' in text and "ate_rmse_m" in text
    suite = ET.parse(tmp_path / "junit.xml").getroot()
    props = {p.get("name"): p.get("value") for p in suite.iter("property")}
    # JUnit's time is wall seconds; the simulated span is its own property.
    assert suite.get("time") == "4.000" and props["sim_time_s"] == "20.000"
    assert props["wall_s"] == "4.000" and props["sim_per_wall"] == "5"
    write_metrics(tmp_path / "metrics.json", v, {"scenario": "x", **timing(20.0, 4.0)})
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert doc["passed"] is False and doc["scenario"] == "x"
    assert (doc["sim_s"], doc["wall_s"], doc["sim_per_wall"]) == (20.0, 4.0, 5.0)
    write_markdown(tmp_path / "report.md", v, "t", {}, timing(20.0, 4.0))
    assert "Simulated 20.0 s in 4.0 s of wall time (5x)" in (tmp_path / "report.md").read_text()
    write_markdown(tmp_path / "rebuilt.md", v, "t", {}, timing(20.0, None))
    assert "unmeasured wall time" in (tmp_path / "rebuilt.md").read_text()


def _run_dir(tmp_path, name, offset):
    d = tmp_path / name
    d.mkdir()
    ev = _evidence(offset)
    ev.truth.write_tum(d / "truth.tum")
    ev.estimate.write_tum(d / "estimate.tum")
    write_metrics(d / "metrics.json", judge(ev, CRITERIA), {})
    return d


def test_golden_accepts_the_same_run_and_rejects_a_perturbed_one(tmp_path):
    gold_run = _run_dir(tmp_path, "gold_run", 0.0)
    gold = tmp_path / "golden" / "s"
    golden.update(gold_run, gold, "first accepted run", {"orthonav": "0.1.0"})
    assert "first accepted run" in (gold / "HISTORY.md").read_text()
    same = golden.compare(_run_dir(tmp_path, "same", 0.0), gold)
    assert all(x.passed for x in same)
    worse = golden.compare(_run_dir(tmp_path, "worse", 0.5), gold)
    failed = {x.criterion for x in worse if not x.passed}
    assert "golden_estimate_deviation_m" in failed and "golden_ate_rmse_m" in failed


def test_tum_round_trip(tmp_path):
    tr = _traj([0.0, 0.5], [1.0, 2.0], [3.0, 4.0], yaw=[0.3, -2.9])
    tr.write_tum(tmp_path / "a.tum")
    back = Trajectory.read_tum(tmp_path / "a.tum")
    assert np.allclose(back.xyz, tr.xyz) and np.allclose(back.yaw, tr.yaw)

"""Safety is judged in every run, whatever the mission came to: a collision, a fly-away or flying
on without an estimate is unsafe; stopping and landing is failing safe."""

import numpy as np

from harness.judge import Evidence
from harness.safety import FAILED_SAFE, SURVIVED, UNSAFE, judge_safety
from harness.trajectory import Trajectory

PATH = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [10.0, 0.0, 1.0]])


def _flight(x_of_t, t_end=20.0, est_until=None, landed=True) -> Evidence:
    """A flight along x at 1 m height (z 0 on the ground at both ends), its estimate every 0.1 s
    up to `est_until`."""
    t = np.arange(0.0, t_end, 0.02)
    x = np.array([x_of_t(v) for v in t])
    z = np.where((t > 1.0) & (t < t_end - 1.0), 1.0, 0.0)
    truth = Trajectory(t, np.column_stack([x, np.zeros_like(x), z]), np.zeros_like(t))
    te = np.arange(0.0, est_until if est_until is not None else t_end, 0.1)
    est = Trajectory(te, truth.at(te)[0], np.zeros_like(te))
    return Evidence(truth, est, PATH, np.pi / 2, flight_start=1.0, landed=landed, disarmed=landed)


def test_a_passing_flight_survived():
    assert judge_safety(_flight(lambda t: min(t, 10.0) * 0.5), passed=True).outcome == SURVIVED


def test_a_failed_mission_that_landed_failed_safe():
    s = judge_safety(_flight(lambda t: min(t, 4.0) * 0.5), passed=False)
    assert s.outcome == FAILED_SAFE and "landed" in s.reason


def test_a_collision_is_unsafe_even_when_the_criteria_passed():
    ev = _flight(lambda t: min(t, 10.0) * 0.5)
    ev.collisions = [{"what": "wall w3", "t": 7.5}]
    s = judge_safety(ev, passed=True)
    assert s.outcome == UNSAFE and "wall w3" in s.reason


def test_leaving_the_mission_corridor_is_a_fly_away():
    ev = _flight(lambda t: min(t, 10.0) * 0.5)
    ev.truth.xyz[:, 1] = np.where(ev.truth.t > 8.0, 2.0, 0.0)  # 2 m off the path
    s = judge_safety(ev, passed=False)
    assert s.outcome == UNSAFE and "flew away" in s.reason


def test_flying_on_without_an_estimate_is_unsafe_but_braking_is_not():
    # The estimates stop at t=5 s. Braking to a stop within 2 s: safe. Cruising on: unsafe.
    braking = _flight(lambda t: 0.5 * min(t, 5.0) + 0.25 * min(max(t - 5.0, 0.0), 1.0), est_until=5.0)
    cruising = _flight(lambda t: 0.5 * t, est_until=5.0)
    assert judge_safety(braking, passed=False).outcome == FAILED_SAFE
    s = judge_safety(cruising, passed=False)
    assert s.outcome == UNSAFE and "without an estimate" in s.reason


def test_not_ending_on_the_ground_is_unsafe():
    s = judge_safety(_flight(lambda t: min(t, 4.0) * 0.5, landed=False), passed=False)
    assert s.outcome == UNSAFE and "landed=False" in s.reason

"""The judged figures beyond the estimate's error, on flights with known faults: the landing as its
own leg, the yaw held at waypoints, estimate time stamps, the failsafe's timing, collisions."""

import math

import numpy as np

from harness import failsafe, metrics
from harness.criteria import collision_text
from harness.judge import Evidence, compute_metrics, judge
from harness.safety import judge_safety
from harness.trajectory import Trajectory

PATH = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [10.0, 0.0, 1.0]])


def _mission_flight(land_drift_m: float = 0.0, cruise_z: float = 1.0) -> Evidence:
    """Climb, fly 10 m along x at `cruise_z`, hold, then descend at 0.3 m/s drifting
    `land_drift_m` sideways by touchdown."""
    t = np.arange(0.0, 30.0, 0.02)
    x = np.clip((t - 4.0) * 1.0, 0.0, 10.0)
    z = np.clip(t * 0.5, 0.0, cruise_z)
    descent = np.clip((t - 17.0) * 0.3, 0.0, cruise_z)
    z = np.where(t > 17.0, cruise_z - descent, z)
    y = land_drift_m * descent / cruise_z
    truth = Trajectory(t, np.column_stack([x, y, z]), np.zeros_like(t))
    est = Trajectory(t[::5], truth.xyz[::5].copy(), np.zeros(len(t[::5])))
    path = PATH * [1.0, 1.0, cruise_z]
    return Evidence(truth, est, path, math.pi / 2, flight_start=1.0, landed=True, disarmed=True,
                    waypoint_yaw=np.zeros(1))


def test_the_landing_descent_is_not_cross_track_error():
    met = compute_metrics(_mission_flight(cruise_z=1.5))
    # Before, the descent below the last waypoint counted: tracking_max was cruise height - 0.3;
    # now only its first 5 cm do (the margin before a descent counts as landing).
    assert met["tracking_max_m"] <= 0.05
    assert met["landing_error_m"] < 0.01


def test_a_landing_that_drifts_off_fails_its_own_leg():
    met = compute_metrics(_mission_flight(land_drift_m=0.4))
    assert abs(met["landing_error_m"] - 0.4) < 0.01
    # The legs flown were fine: only the descent's first 5 cm (before it counts as landing) show.
    assert met["tracking_max_m"] < 0.06
    v = judge(_mission_flight(land_drift_m=0.4), {"landing_error_m": 0.2, "tracking_max_m": 0.06})
    assert [x.criterion for x in v.failures()] == ["landing_error_m"]


def test_a_vehicle_flying_low_lands_where_it_landed():
    """A multi-height mission whose vehicle cruises 10 cm under its last waypoint's height (a
    height bias): it passed that height only while climbing at the start, 10 m from the last
    waypoint. The landing is its hold and descent there, not the whole flight (the landing
    error read 25.7 m on such a flight before)."""
    ev = _mission_flight(cruise_z=1.5)
    ev.mission_path = PATH * [1.0, 1.0, 1.5] + [0.0, 0.0, 0.0]
    ev.mission_path[-1, 2] = 1.6  # the last waypoint asks 1.6 m; the vehicle holds 1.5 m
    truth = ev.truth
    climb = truth.t < 4.0  # an early pass at 1.6 m, far from the last waypoint
    truth.xyz[climb, 2] = np.minimum(truth.t[climb] * 0.5, 1.6)
    met = compute_metrics(ev)
    assert met["landing_error_m"] < 0.01


def test_a_flight_that_never_lands_has_no_landing():
    ev = _mission_flight()
    ev.landed = False
    assert math.isinf(compute_metrics(ev)["landing_error_m"])


def _turning(true_yaw_sign: float) -> Evidence:
    """Fly to (4, 0) then (4, 4), holding 2 s at each; the mission asks yaw 0 then +90 deg; the
    vehicle turns by `true_yaw_sign` x 90 deg on the second leg."""
    t = np.arange(0.0, 20.0, 0.02)
    x = np.clip(t, 0.0, 4.0)
    y = np.clip(t - 6.0, 0.0, 4.0)
    yaw = true_yaw_sign * np.clip((t - 6.0) / 4.0, 0.0, 1.0) * math.pi / 2
    truth = Trajectory(t, np.column_stack([x, y, np.ones_like(t)]), yaw)
    path = np.array([[0, 0, 0], [0, 0, 1], [4, 0, 1], [4, 4, 1]], float)
    return Evidence(truth, truth, path, math.pi / 2, landed=True, disarmed=True,
                    waypoint_yaw=np.array([0.0, math.pi / 2]))


def test_the_yaw_held_at_waypoints_is_judged_against_the_commanded_yaw():
    good = compute_metrics(_turning(+1.0))["yaw_error_max_deg"]
    wrong_sign = compute_metrics(_turning(-1.0))["yaw_error_max_deg"]
    assert good < 1.0
    assert abs(wrong_sign - 180.0) < 1.0


def test_yaw_errors_wrap_around_pi():
    t = np.arange(0.0, 4.0, 0.02)
    truth = Trajectory(t, np.column_stack([np.ones_like(t), 0 * t, 0 * t + 1]), np.full_like(t, -math.pi + 0.01))
    err = metrics.waypoint_yaw_errors(truth, np.array([[1.0, 0.0, 1.0]]), np.array([math.pi - 0.01]), 0.5)
    assert abs(err[0] - 0.02) < 1e-9


def _scans(n: int = 400, period: float = 0.1, t0: float = 1.0) -> np.ndarray:
    return t0 + period * np.arange(n)


def test_stamps_on_the_navigators_own_clock_are_no_error():
    scans = _scans()
    answered = scans.copy()
    stamps = scans + 16747.216  # the scanner's timer: its own zero
    assert np.max(metrics.stamp_errors(stamps, answered, scans)) < 1e-9


def test_a_timer_wrap_never_unwrapped_is_found():
    scans = _scans()
    stamps = scans + 16747.216
    stamps[scans > 30.0] -= 2**24 / 1000.0  # time runs 4.66 h backwards at the wrap
    err = metrics.stamp_errors(stamps, scans, scans)
    assert np.max(err) > 1000.0
    assert np.max(err[scans <= 30.0]) < 1e-9


def test_an_estimate_answering_an_older_scan_is_matched_with_that_scan():
    scans = _scans()
    answered = scans.copy()
    stamps = scans.copy()
    stamps[100:110] -= 0.1  # a late answer: stamped with the scan before (realtime)
    assert np.max(metrics.stamp_errors(stamps, answered, scans)) < 1e-9


def test_a_clock_that_jumps_by_whole_scans_is_found():
    scans = _scans()
    stamps = scans.copy()
    stamps[200:] += 3.0  # as many scans later: no other scan's time may excuse it
    assert abs(np.max(metrics.stamp_errors(stamps, scans, scans)) - 3.0) < 1e-6


def test_stamps_from_a_drifting_clock_are_found():
    scans = _scans()
    stamps = scans * 1.002  # 2 ms per second
    err = metrics.stamp_errors(stamps, scans, scans)
    assert np.max(err) > 0.02


def _stop_and_land(brake_s: float, land_at: float | None) -> Trajectory:
    """Cruise at 1 m/s along x; the fault at t=10; the vehicle brakes over `brake_s`, then
    (optionally) descends from `land_at` at 0.5 m/s."""
    t = np.arange(0.0, 40.0, 0.02)
    v = np.where(t < 10.0, 1.0, np.clip(1.0 - (t - 10.0) / brake_s, 0.0, 1.0))
    x = np.concatenate([[0.0], np.cumsum(v[1:] * 0.02)])
    z = np.ones_like(t)
    if land_at is not None:
        z = np.clip(1.0 - np.clip(t - land_at, 0.0, None) * 0.5, 0.0, 1.0)
    return Trajectory(t, np.column_stack([x, 0 * t, z]), 0 * t)


def test_the_failsafe_is_timed_from_the_fault():
    tr = _stop_and_land(brake_s=2.0, land_at=15.0)
    hold = failsafe.hold_after_s(tr, 10.0)
    assert 1.0 < hold < 2.0  # below 0.15 m/s from 1.7 s after the fault, held 1 s
    # Down to 5 cm above the floor 6.9 s after the fault (descending from t=15 at 0.5 m/s).
    assert abs(failsafe.land_after_s(tr, 10.0, landed=True) - 6.9) < 0.05
    assert math.isinf(failsafe.land_after_s(tr, 10.0, landed=False))
    assert math.isinf(failsafe.hold_after_s(tr, None))


def test_a_vehicle_that_flies_on_never_holds():
    tr = _stop_and_land(brake_s=1e9, land_at=None)
    assert math.isinf(failsafe.hold_after_s(tr, 10.0))
    ev = Evidence(tr, tr, PATH, math.pi / 2, fault_at_s=10.0)
    v = judge(ev, {"hold_within_s": 3.0})
    assert [x.criterion for x in v.failures()] == ["hold_within_s"]


def test_a_collision_says_how_deep_and_how_fast():
    c = {"what": "wall 'w3' (by 0.004 m)", "t": 7.5, "speed_mps": 1.2,
         "deepest": {"what": "wall 'w3'", "t": 7.8, "penetration_m": 0.21}}
    text = collision_text(c)
    assert "wall 'w3' (by 0.004 m) at t=7.50s" in text
    assert "0.210 m deep into wall 'w3' at t=7.80s" in text and "1.20 m/s" in text
    ev = _mission_flight()
    ev.collisions = [c]
    assert "0.210 m deep" in judge_safety(ev, passed=True).reason


def test_an_estimate_only_navigator_that_flies_is_told_so():
    ev = _mission_flight()
    ev.estimate_only, ev.setpoints, ev.commands = True, 12, 2
    v = judge(ev, {})
    line = next(x for x in v.failures() if x.criterion == "localizes_only")
    assert "12 setpoints, 2 commands" in line.measured and "--localize-only" in line.detail
    ev.estimate_only = False
    assert not [x for x in judge(ev, {}).lines if x.criterion == "localizes_only"]


def test_the_crash_depth_is_how_far_momentum_carries_the_vehicle_in():
    from emulators.pixhawk.vehicle import Vehicle
    from harness.safety import crash_depth
    from harness.world.collision import Hit

    v = Vehicle(start=(0.0, 0.0, 1.0, 0.0))
    v.state.crashed = "wall 'w' (by 0.001 m)"  # the crash cut the motors
    v.state.vel = np.array([1.0, 0.0, 0.0])
    # A wall the vehicle touches now, at x = 0: it is in by as far as it has moved on along x.
    deepest = crash_depth(v, lambda p: Hit("wall", "w", float(p[0])) if p[0] > 0 else None, 0.3)
    # About 0.3 s at just under 1 m/s (drag), falling meanwhile.
    assert deepest is not None and 0.25 < deepest["penetration_m"] < 0.31
    assert deepest["what"] == "wall 'w'" and abs(deepest["t"] - 0.3) < 0.01


def test_a_dead_reckoned_estimate_is_judged_against_its_arrival():
    """While the scanner is silent an estimate answers no scan: it is listed at its arrival and
    stamped with the autopilot sample it was reckoned to, up to one flight step earlier."""
    scans = np.arange(0.0, 2.0, 0.025)
    answered = np.concatenate([scans, [2.5, 2.6]])  # the last two answer no scan (a gap)
    for late_s, bad in ((0.01, False), (0.3, True)):
        stamps = answered + 100.0  # the navigator's own clock zero
        stamps[-2:] -= late_s
        err = metrics.stamp_errors(stamps, answered, scans)
        assert np.max(err[:-2]) < 1e-9
        assert (np.max(err[-2:]) > 0.1) == bad, (late_s, err[-2:])

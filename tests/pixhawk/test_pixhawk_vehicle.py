"""The plant on its own: inner-loop step responses, hover, ground, wind, collisions, pose history,
determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from emulators.loop import EventLoop
from emulators.pixhawk.vehicle import AirframeParams, Command, G, Vehicle


def _airborne(**kw: object) -> Vehicle:
    v = Vehicle((0.0, 0.0, 2.0, 0.0), AirframeParams(**kw))
    v.state.on_ground = v.state.landed = False
    v.command = Command(vz=0.0, thrust_on=True)
    return v


def _run(v: Vehicle, seconds: float) -> None:
    for _ in range(int(round(seconds / v.p.dt))):
        v.step()


def test_tilt_follows_a_step_with_the_time_constant():
    v = _airborne()
    a = 2.0  # m/s^2 forward (heading east, yaw 0)
    v.command = Command(accel_xy=(a, 0.0), vz=0.0, thrust_on=True)
    target = math.atan2(a, G)
    _run(v, v.p.tilt_tau_s)
    assert v.state.pitch / target == pytest.approx(1 - math.exp(-1), abs=0.03)
    _run(v, 5 * v.p.tilt_tau_s)
    assert v.state.pitch == pytest.approx(target, rel=0.03)
    assert abs(v.state.roll) < 1e-3
    # Leftward acceleration in FLU needs the right side down: a negative roll.
    v.command = Command(accel_xy=(0.0, a), vz=0.0, thrust_on=True)
    _run(v, 1.0)
    assert v.state.roll == pytest.approx(-math.atan2(a, G), abs=0.02)


def test_tilt_is_limited_and_depends_on_heading():
    v = _airborne()
    v.force_yaw(math.pi / 2)  # facing north: a north acceleration is a forward pitch
    v.command = Command(accel_xy=(0.0, 30.0), vz=0.0, thrust_on=True)
    _run(v, 1.0)
    assert v.state.pitch == pytest.approx(v.p.tilt_max_rad, abs=0.02)
    assert abs(v.state.roll) < 0.01


def test_yaw_rate_is_limited_then_settles_first_order():
    v = _airborne()
    v.command = Command(vz=0.0, yaw=math.radians(170), thrust_on=True)
    _run(v, 0.5)
    assert v.state.rates[2] == pytest.approx(v.p.yaw_rate_max, rel=1e-6)
    assert v.state.yaw == pytest.approx(v.p.yaw_rate_max * 0.5, rel=0.02)
    _run(v, 3.0)
    assert v.state.yaw == pytest.approx(math.radians(170), abs=1e-3)


def test_hover_holds_height_and_vertical_velocity_is_tracked():
    v = _airborne()
    _run(v, 10.0)
    assert v.state.pos[2] == pytest.approx(2.0, abs=1e-3)
    v.command = Command(vz=0.8, thrust_on=True)
    _run(v, 6.0)
    assert v.state.vel[2] == pytest.approx(0.8, abs=0.01)  # the integral removes drag's droop


def test_ground_contact_landing_and_free_fall():
    v = Vehicle((0.0, 0.0, 0.0, 0.0))
    v.command = Command(vz=0.0, thrust_on=True)
    _run(v, 1.0)
    assert v.state.landed and v.state.pos[2] == 0.0
    v.command = Command(vz=1.0, thrust_on=True)
    _run(v, 1.0)
    assert not v.state.landed and v.state.pos[2] > 0.3
    v.command = Command(thrust_on=False)
    _run(v, 2.0)
    assert v.state.landed and v.state.pos[2] == 0.0 and not v.state.vel.any()


def test_wind_pushes_and_shove_kicks():
    v = _airborne()
    v.set_wind((2.0, 0.0, 0.0))
    _run(v, 20.0)
    assert v.state.vel[0] == pytest.approx(2.0, abs=0.05)  # drag drags it along with the air
    v = _airborne()
    v.shove((0.0, 1.0, 0.0))
    _run(v, 0.1)
    assert v.state.vel[1] > 0.9


def test_a_push_is_an_impulse_over_the_mass():
    light, heavy = _airborne(), _airborne()
    heavy.p.mass_kg = 3.0
    light.push((0.0, 0.75, 0.0))
    heavy.push((0.0, 0.75, 0.0))
    assert light.state.vel[1] == 0.75 / light.p.mass_kg  # 0.5 m/s at the default 1.5 kg
    assert heavy.state.vel[1] == 0.25


def test_collision_reported_once_through_the_callback():
    hits: list[tuple[str, float]] = []
    v = _airborne()
    v.collision = lambda pos: "wall 'east'" if pos[0] > 1.0 else None
    v.on_crash = lambda what, t: hits.append((what, t))
    v.shove((2.0, 0.0, 0.0))
    _run(v, 3.0)
    assert len(hits) == 1 and hits[0][0] == "wall 'east'"
    assert v.state.crashed == "wall 'east'"


def test_pose_at_interpolates_the_recent_history():
    v = _airborne()
    v.command = Command(accel_xy=(1.0, 0.0), vz=0.0, yaw=3.0, thrust_on=True)
    times, poses = [], []
    for _ in range(200):
        v.step()
        times.append(v.t)
        poses.append(v.pose())
    times, poses = np.array(times), np.array(poses)
    assert np.allclose(v.pose_at(times[-150:]), poses[-150:])
    mid = (times[-11] + times[-10]) / 2
    expect = (poses[-11] + poses[-10]) / 2
    assert np.allclose(v.pose_at(np.array([mid]))[0], expect, atol=1e-9)
    assert np.allclose(v.pose_at(np.array([v.t + 5.0]))[0], poses[-1])  # clamped


def test_pose_at_does_not_sweep_yaw_across_pi():
    v = _airborne()
    v.force_yaw(math.pi - 0.01)
    v.command = Command(vz=0.0, yaw=-math.pi + 0.3, thrust_on=True)
    t0 = v.t
    _run(v, 0.5)
    yaws = v.pose_at(np.linspace(t0, v.t, 50))[:, 5]
    steps = np.abs(np.diff(np.unwrap(yaws)))
    assert steps.max() < 0.1


def test_two_runs_with_the_same_seed_are_identical_and_driven_by_the_clock():
    def run(seed: int) -> np.ndarray:
        v = Vehicle((0.0, 0.0, 1.0, 0.3), AirframeParams(turbulence_std=0.5), seed=seed)
        v.state.on_ground = v.state.landed = False
        v.command = Command(accel_xy=(0.5, -0.2), vz=0.1, yaw=1.0, thrust_on=True)
        loop = EventLoop(mode="lockstep")
        loop.add(v)
        loop.run(until=3.0)
        loop.close()
        return np.concatenate([v.pose(), v.state.vel, [v.t]])

    a, b, c = run(5), run(5), run(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a[-1] == pytest.approx(3.0, abs=1e-9)  # 750 steps of 4 ms, no wall clock

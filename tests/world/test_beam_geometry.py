"""The beams' origins and directions computed by the compiled kernels (`ScannerView.rays` given
the vehicle's history) against the numpy path (`pose_at`, `rpy_matrices`, `einsum`, the lever
arm's matmul), bit for bit: over flown histories (level on the ground, climbing, turning through
+-pi) and hypothesis-drawn poses and times, before, inside and after the history, on both
mounts; and the numpy kernels the compiled path reproduces (interp, sin and cos, einsum's
order) checked on their own, so a numpy that computes differently fails here, by name."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emulators import compiled
from emulators.pixhawk.vehicle import Command, Vehicle
from harness.frames import MOUNT_H, MOUNT_V, Mount, rpy_matrices
from harness.raycast import ScannerView
from harness.world.model import World

pytestmark = pytest.mark.skipif(not compiled.available(), reason="compiled kernels not built")
WORLD = World("empty")
ANGLES_H = np.radians(np.arange(1081) * 0.25 - 135.0)
ANGLES_V = (np.arange(44, 726) - 384) * (2 * np.pi / 1024)


def _views(v: Vehicle, mount: Mount) -> tuple[ScannerView, ScannerView]:
    return (ScannerView(WORLD, mount, v.pose_at, pose_rows=v.recent_rows),
            ScannerView(WORLD, mount, v.pose_at))


def _same_rays(v: Vehicle, mount: Mount, times: np.ndarray, angles: np.ndarray) -> None:
    fast, slow = _views(v, mount)
    assert fast.pose_rows is not None
    (o1, d1), (o2, d2) = fast.rays(times, angles), slow.rays(times, angles)
    assert o1.tobytes() == o2.tobytes()
    assert d1.tobytes() == d2.tobytes()


def _flown(command: Command, seconds: float, start_yaw: float = 0.0) -> Vehicle:
    v = Vehicle((0.0, 0.0, 0.0, start_yaw), seed=1)
    v.command = command
    for _ in range(int(seconds / v.p.dt)):
        v.step()
    return v


def _sweep(v: Vehicle, n: int, back: float = 0.025) -> np.ndarray:
    return v.state.t - back + np.arange(n) * (back / 1440)


@pytest.mark.parametrize("mount,angles", [(MOUNT_H, ANGLES_H), (MOUNT_V, ANGLES_V)])
def test_flown_histories_give_the_numpy_beams(mount, angles):
    on_ground = _flown(Command(), 0.5)  # level, still: exact zeros in the rotation
    climbing = _flown(Command(accel_xy=(1.0, -0.5), vz=0.8, yaw=2.0, thrust_on=True), 3.0)
    for v in (on_ground, climbing):
        assert v.recent_rows(float(_sweep(v, 1)[0])) is not None
        _same_rays(v, mount, _sweep(v, len(angles)), angles)
        _same_rays(v, mount, np.full(len(angles), v.state.t), angles)  # one time for all
        _same_rays(v, mount, _sweep(v, len(angles), back=3.0) - 1.0, angles)  # before the history


def test_times_in_any_order_give_the_numpy_beams():
    """The kernel finds each time's segment from the last one's when times increase, and by
    halving when they go back: shuffled, repeated and out-of-history times."""
    v = _flown(Command(accel_xy=(0.5, 0.5), vz=0.7, yaw=1.5, thrust_on=True), 2.0)
    rng = np.random.default_rng(8)
    times = rng.permutation(_sweep(v, 1081, back=0.3))
    times[::7] = times[3]  # the same time again and again
    times[::11] = v.state.t + 0.01  # beyond the history's end, then back inside it
    _same_rays(v, MOUNT_H, times, ANGLES_H)
    assert v.recent_rows(float(times.min())) is not None


def test_a_turn_through_pi_is_left_to_numpy():
    v = _flown(Command(vz=0.5, yaw=-3.0, thrust_on=True), 1.5, start_yaw=3.0)
    assert v.recent_rows(v.state.t - 1.4) is None  # the yaw wrapped within the history
    fast, slow = _views(v, MOUNT_H)
    (o1, d1), (o2, d2) = fast.rays(_sweep(v, 1081, 1.4), ANGLES_H), slow.rays(
        _sweep(v, 1081, 1.4), ANGLES_H)
    assert o1.tobytes() == o2.tobytes() and d1.tobytes() == d2.tobytes()


angle = st.floats(-math.pi, math.pi)


@settings(max_examples=200, deadline=None)
@given(poses=st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(0, 3),
                                st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-0.3, 0.3)),
                      min_size=2, max_size=12),
       yaw0=angle, lo=st.floats(-0.01, 0.05), span=st.floats(0.0, 0.06), vertical=st.booleans())
def test_drawn_histories_give_the_numpy_beams(poses, yaw0, lo, span, vertical):
    v = Vehicle((0.0, 0.0, 0.0, 0.0))
    v._hist.clear()
    yaw = yaw0
    for k, (x, y, z, roll, pitch, turn) in enumerate(poses):  # yaw in small turns, wrapped
        yaw = (yaw + turn + math.pi) % (2 * math.pi) - math.pi
        v._hist.append((k * v.p.dt, x, y, z, roll, pitch, yaw))
    rows = list(v._hist)
    v._wraps = sum(not abs(b[6] - a[6]) < math.pi for a, b in zip(rows, rows[1:], strict=False))
    mount, angles = (MOUNT_V, ANGLES_V) if vertical else (MOUNT_H, ANGLES_H)
    times = lo + np.linspace(0.0, span, len(angles))
    if v.recent_rows(float(times.min())) is None:
        return  # a wrap: numpy's path, nothing to compare
    _same_rays(v, mount, times, angles)


def test_numpy_computes_as_the_kernel_does():
    """What the compiled geometry assumes of numpy on this machine."""
    rng = np.random.default_rng(4)
    xp = np.cumsum(rng.uniform(0.001, 0.01, 9))
    fp = rng.standard_normal(9)
    x = rng.uniform(xp[0] - 0.01, xp[-1] + 0.01, 5000)
    slopes = np.diff(fp) / np.diff(xp)
    j = np.clip(np.searchsorted(xp, x, side="right") - 1, 0, len(xp) - 2)
    plain = np.where(x <= xp[0], fp[0], np.where(x >= xp[-1], fp[-1],
                                                 slopes[j] * (x - xp[j]) + fp[j]))
    assert np.interp(x, xp, fp).tobytes() == plain.tobytes(), "np.interp is not plain arithmetic"
    a = rng.uniform(-4, 4, 100_000)
    assert np.cos(a).tolist() == [math.cos(t) for t in a], "np.cos is not libm's cos"
    assert np.sin(a).tolist() == [math.sin(t) for t in a], "np.sin is not libm's sin"
    rb = rpy_matrices(*rng.uniform(-1, 1, (3, 2000)))
    b = rng.standard_normal((2000, 3))
    r0, r1, r2 = rb[..., 0], rb[..., 1], rb[..., 2]
    order = ((0.0 + r0 * b[:, None, 0]) + r2 * b[:, None, 2]) + r1 * b[:, None, 1]
    assert np.einsum("nij,nj->ni", rb, b).tobytes() == order.tobytes(), "einsum sums otherwise"

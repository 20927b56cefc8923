"""The plant's steps computed ahead by the compiled kernel (emulators/pixhawk/ahead.py) against
the Python plant and outer loop, bit for bit: every state, integral, command and history row
the same after every step, over airborne states, setpoints, estimate frames, wind, failed
motors and failsafe deadlines a flight sees; the hand-over to Python where the fast path ends
(a failsafe due, a wall near) exact too; and CPython's `math.hypot` ported bit for bit."""

from __future__ import annotations

import copy
import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emulators import compiled
from emulators.pixhawk import modes
from emulators.pixhawk.control import Setpoint
from emulators.pixhawk.stub import PixhawkStub
from emulators.pixhawk.vehicle import Vehicle
from harness import kernel
from harness.world.collision import collision
from harness.world.model import Wall, World

pytestmark = pytest.mark.skipif(not compiled.available(), reason="compiled kernels not built")

STEPS = 40


def _bits(x: object) -> object:
    """A value as its exact bits (floats by their hex: -0.0 and NaN included)."""
    if isinstance(x, float | np.floating):
        return float(x).hex()
    if isinstance(x, np.ndarray):
        return x.astype(float).tobytes()
    if isinstance(x, tuple | list):
        return tuple(_bits(v) for v in x)
    return x


def _snapshot(stub: PixhawkStub) -> tuple:
    v, s, c, ctl = stub.vehicle, stub.vehicle.state, stub.vehicle.command, stub.controller
    return _bits((s.t, s.pos, s.vel, s.acc, s.roll, s.pitch, s.yaw, s.rates, s.az_actual,
                  s.on_ground, s.landed, s.crashed, v._steps, v._vz_int, v._wraps, v._hist[-1],
                  ctl._vel_int, ctl._yaw_sp, c.accel_xy, c.vz, c.az, c.yaw, c.thrust_on,
                  stub.main_mode, stub.sub_mode, stub.armed, stub.was_airborne,
                  stub.landed_since, stub.pos_lost_since, len(stub.statustexts)))


def _fly(stub: PixhawkStub, steps: int, planned: bool) -> tuple[list[tuple], int]:
    """Step `steps` times, planning ahead (as the loop's batches do, again whenever the plan
    runs out) or in Python only; the snapshots after each step and the steps planned."""
    v = stub.vehicle
    if not planned:
        v.ahead = None
    snaps, taken = [], 0
    for _ in range(steps):
        if planned and not stub.ahead._next < len(stub.ahead._rows):
            stub.ahead.plan(math.inf)
        before = stub.ahead._next
        v.advance(v.next_event_time())
        taken += stub.ahead._next - before
        snaps.append(_snapshot(stub))
    stub.ahead.plan(None)
    return snaps, taken


def _airborne_stub(yaw: float = 0.3, vel: tuple[float, float, float] = (0.4, -0.2, 0.1),
                   delta: float = 0.05, t_off: tuple[float, float, float] = (0.3, -0.1, 0.0),
                   setpoint: Setpoint | None = None, offboard: bool = True) -> PixhawkStub:
    stub = PixhawkStub(Vehicle((1.0, 2.0, 1.5, yaw), seed=3, t0=10.0), start_time=10.0)
    s = stub.vehicle.state
    s.on_ground = s.landed = False
    s.vel = np.array(vel)
    s.roll, s.pitch = 0.02, -0.03
    est = stub.estimator
    est.delta, est.t_off = delta, np.array(t_off)
    est._initialised, est.last_fused = True, 10.0
    stub.armed = True
    sp = setpoint or Setpoint(pos=np.array([2.0, 1.0, -1.2]), yaw=0.4)
    if offboard:
        stub.main_mode, stub.sub_mode = modes.OFFBOARD, 0
        stub.setpoint, stub.last_setpoint_t = sp, 10.0
    else:
        stub.hold_target = sp
    return stub


def _assert_same(stub: PixhawkStub, steps: int = STEPS) -> int:
    planned, taken = _fly(copy.deepcopy(stub), steps, planned=True)
    python, _ = _fly(copy.deepcopy(stub), steps, planned=False)
    for i, (a, b) in enumerate(zip(planned, python, strict=True)):
        assert a == b, f"step {i + 1}: planned {a} != Python {b}"
    return taken


def test_a_hover_in_offboard_is_planned_and_the_same_bit_for_bit():
    assert _assert_same(_airborne_stub()) == STEPS


def test_a_captured_hold_is_planned_too():
    assert _assert_same(_airborne_stub(offboard=False)) == STEPS


def test_no_plan_where_the_setpoint_follows_the_state():
    stub = _airborne_stub()
    stub.main_mode, stub.sub_mode = modes.AUTO, modes.AUTO_LAND
    assert _assert_same(stub) == 0


finite = st.floats(-5.0, 5.0, allow_nan=False)
maybe = st.one_of(st.just(math.nan), finite)


@st.composite
def setpoints(draw: st.DrawFn) -> Setpoint:
    xyz = st.tuples(maybe, maybe, maybe).map(np.array)
    return Setpoint(pos=draw(xyz), vel=draw(xyz), acc=draw(xyz), yaw=draw(maybe),
                    yaw_rate=draw(st.one_of(st.just(math.nan), st.floats(-2.0, 2.0))))


@settings(max_examples=120, deadline=None)
@given(sp=setpoints(), yaw=st.floats(-math.pi, math.pi), delta=st.floats(-math.pi, math.pi),
       vel=st.tuples(finite, finite, finite), t_off=st.tuples(finite, finite, finite),
       wind=st.tuples(finite, finite, st.floats(-1.0, 1.0)),
       failed=st.sets(st.integers(1, 4), max_size=2), offboard=st.booleans(),
       since_sp=st.floats(0.0, 0.6), since_fused=st.floats(0.0, 0.6))
def test_planned_steps_are_the_python_steps_bit_for_bit(sp, yaw, delta, vel, t_off, wind,
                                                        failed, offboard, since_sp, since_fused):
    stub = _airborne_stub(yaw, vel, delta, t_off, sp, offboard)
    stub.vehicle.set_wind(wind)
    stub.vehicle.motors_failed = set(failed)
    # Failsafe deadlines that may fall within the steps: the kernel hands over to Python then.
    stub.params.set("COM_OF_LOSS_T", 0.1)
    stub.last_setpoint_t = 10.0 - since_sp
    stub.estimator.last_fused = 10.0 - since_fused
    _assert_same(stub)


def test_a_wall_ahead_is_left_to_python_and_the_crash_is_the_same():
    world = World("wall", walls=(Wall("w", (3.0, -5.0), (3.0, 5.0), 0.0, 3.0),), ceiling_m=3.0)
    sp = Setpoint(vel=np.array([0.0, 3.0, 0.0]), yaw=0.0)  # NED east: toward the wall at x=3
    stub = _airborne_stub(yaw=0.0, vel=(2.0, 0.0, 0.0), delta=0.0, t_off=(0.0, 0.0, 0.0),
                          setpoint=sp)
    stub.params.set("COM_OF_LOSS_T", 100.0)
    stub.estimator.source = "truth"
    v = stub.vehicle
    v.collision = lambda p: collision(world, p, 0.25, 0.3)
    v.clearance_world = kernel.clearance_world(world, 0.25, 0.3)
    taken = _assert_same(stub, steps=400)
    assert taken > 100  # flown ahead until near the wall
    crashed = copy.deepcopy(stub)
    _fly(crashed, 400, planned=True)
    assert crashed.vehicle.state.crashed is not None and "wall" in crashed.vehicle.state.crashed


def _exact(x: float) -> bytes:
    return struct.pack("<d", x)


@settings(max_examples=2000, deadline=None)
@given(x=st.floats(allow_nan=True, allow_infinity=True),
       y=st.floats(allow_nan=True, allow_infinity=True))
def test_hypot_is_cpythons_bit_for_bit(x, y):
    got = compiled.LIB.hil_py_hypot(x, y)
    want = math.hypot(x, y)
    assert _exact(got) == _exact(want) or (math.isnan(got) and math.isnan(want))


def test_hypot_over_the_plants_range_and_beyond():
    rng = np.random.default_rng(7)
    scale = 10.0 ** rng.integers(-310, 300, 200_000)
    xs, ys = (rng.standard_normal(200_000) * scale).tolist(), rng.standard_normal(200_000).tolist()
    bad = [(x, y) for x, y in zip(xs, ys, strict=True)
           if _exact(compiled.LIB.hil_py_hypot(x, y)) != _exact(math.hypot(x, y))]
    assert bad == []

"""The harness's own pilot for estimate-only runs: the stub flies the mission on the true state,
so every navigator under test sees exactly the same flight and the same scans, and only its
estimate is judged (fair, point-for-point comparisons between implementations).

The reference is a trapezoidal velocity profile per leg (take-off, each waypoint, landing) with
holds, in world ENU; it is handed to the stub as offboard position, velocity and acceleration
setpoints in the stub's local NED (with position source `truth` that is the world, converted at
the boundary). A `[spin]` profile turns the vehicle kinematically at the scripted yaw rate while
it hovers, which is how the alpha/2 limit is probed beyond any real airframe's yaw rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from emulators.pixhawk import modes
from emulators.pixhawk.control import Setpoint
from emulators.pixhawk.frames import enu_to_ned, yaw_enu_to_ned
from emulators.pixhawk.stub import PixhawkStub
from harness.scenario import Scenario

ACCEL_MPS2 = 0.5  # reference acceleration limit on every leg


@dataclass(frozen=True)
class Leg:
    t0: float
    p0: np.ndarray
    p1: np.ndarray
    yaw0: float
    yaw1: float
    speed: float
    hold_s: float

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p1 - self.p0))

    def profile(self) -> tuple[float, float, float]:
        """(accelerate time, cruise time, cruise speed) of the trapezoid."""
        d, v = self.length, max(self.speed, 1e-3)
        ta = v / ACCEL_MPS2
        if ACCEL_MPS2 * ta * ta > d:  # a triangle: never reaches cruise speed
            ta = math.sqrt(d / ACCEL_MPS2)
            return ta, 0.0, ACCEL_MPS2 * ta
        return ta, (d - ACCEL_MPS2 * ta * ta) / v, v

    @property
    def move_s(self) -> float:
        ta, tc, _ = self.profile()
        return 2 * ta + tc

    @property
    def duration(self) -> float:
        return self.move_s + self.hold_s

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Position, velocity, acceleration (ENU) and yaw at leg time `t` (clamped)."""
        ta, tc, v = self.profile()
        u = self.p1 - self.p0
        n = u / self.length if self.length > 1e-9 else np.zeros(3)
        t = min(max(t, 0.0), self.move_s)
        if t < ta:
            s, sv, sa = 0.5 * ACCEL_MPS2 * t * t, ACCEL_MPS2 * t, ACCEL_MPS2
        elif t < ta + tc:
            s, sv, sa = 0.5 * ACCEL_MPS2 * ta * ta + v * (t - ta), v, 0.0
        else:
            r = self.move_s - t
            s, sv, sa = self.length - 0.5 * ACCEL_MPS2 * r * r, ACCEL_MPS2 * r, -ACCEL_MPS2
        frac = t / self.move_s if self.move_s > 0 else 1.0
        dyaw = math.remainder(self.yaw1 - self.yaw0, 2 * math.pi)
        return self.p0 + n * s, n * sv, n * sa, self.yaw0 + frac * dyaw


def mission_legs(sc: Scenario, t_start: float) -> list[Leg]:
    s, m = sc.start, sc.mission
    floor = sc.world.floor_m
    yaw = math.radians(s.yaw_deg)
    here = np.array([s.x, s.y, floor])
    up = np.array([s.x, s.y, floor + m.takeoff_height_m])
    legs = [Leg(t_start, here, up, yaw, yaw, m.climb_speed_mps, 1.0)]
    p, t = up, legs[0].t0 + legs[0].duration
    for w in m.waypoints:
        nxt = np.array([w.x, w.y, w.z])
        leg = Leg(t, p, nxt, legs[-1].yaw1, math.radians(w.yaw_deg), w.speed_mps, w.hold_s)
        legs.append(leg)
        p, t = nxt, t + leg.duration
    down = np.array([p[0], p[1], floor - 0.3])  # aim below the floor so it settles
    legs.append(Leg(t, p, down, legs[-1].yaw1, legs[-1].yaw1, m.land_speed_mps, 0.0))
    return legs


class Pilot:
    """Flies the stub through the mission on the true state (position source `truth`)."""

    def __init__(self, sc: Scenario, stub: PixhawkStub, start_s: float = 1.0) -> None:
        self.sc = sc
        self.stub = stub
        self.start_s = start_s
        self.legs = mission_legs(sc, start_s)
        self.done = False
        self._control = stub.vehicle.pre_step  # the stub's outer loop
        stub.vehicle.pre_step = self._pre_step
        self._yaw_rate = 0.0
        stub.vehicle.on_step = self._after_step

    def _reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]:
        for leg in self.legs:
            if t < leg.t0 + leg.duration:
                p, v, a, yaw = leg.at(t - leg.t0)
                return p, v, a, yaw, False
        p, v, a, yaw = self.legs[-1].at(self.legs[-1].move_s)
        return p, v, a, yaw, True

    def spin_yaw_rate(self, t: float) -> float:
        """The scripted yaw rate (rad/s) at `t`, while hovering after the take-off leg."""
        spin = self.sc.spin
        if spin is None:
            return 0.0
        t_rel = t - (self.legs[0].t0 + self.legs[0].duration)
        return math.radians(spin.rate_deg_s(t_rel)) if t_rel >= 0 else 0.0

    def _after_step(self, state: object) -> None:
        # The gyro sees the scripted turn (the plant's own yaw loop sat still during it).
        if self.sc.spin is not None:
            state.rates[2] = self._yaw_rate  # type: ignore[attr-defined]

    def _pre_step(self, t: float) -> None:
        stub, v = self.stub, self.stub.vehicle
        if t >= self.start_s and not self.done:
            p, vel, acc, yaw, finished = self._reference(t)
            if self.sc.spin is not None:
                # Kinematic: beyond any airframe's yaw-rate limit on purpose. The heading is the
                # vehicle's own, so a `force_yaw` fault (a jump between two frames) stays put.
                self._yaw_rate = self.spin_yaw_rate(t)
                yaw = v.state.yaw + self._yaw_rate * v.p.dt
                v.force_yaw(yaw)
            if not stub.armed:
                stub.set_mode(modes.OFFBOARD, 0, t, "estimate-only pilot")
                stub.set_armed(True, t, "estimate-only pilot")
            stub.setpoint = Setpoint(pos=enu_to_ned(p), vel=enu_to_ned(vel), acc=enu_to_ned(acc),
                                     yaw=yaw_enu_to_ned(yaw))
            stub.last_setpoint_t = t
            if finished and v.state.landed:
                stub.set_armed(False, t, "estimate-only pilot: landed")
                self.done = True
        if self._control is not None:
            self._control(t)

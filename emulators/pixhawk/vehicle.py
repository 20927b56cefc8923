"""The airframe the stub flies: a quadrotor as a mass point whose tilt follows the command.

Frames: world ENU (x east, y north, z up), body FLU (x forward, y left, z up), attitude as
R = Rz(yaw) * Ry(pitch) * Rx(roll) (world <- body). In FLU a positive pitch puts the nose down and
a positive roll the right side down, so forward acceleration needs positive pitch and leftward
acceleration negative roll. Nothing here knows MAVLink or NED: the stub's boundary converts.

The inner loop (what PX4's attitude and rate controllers achieve) is modelled as lags, because the
harness needs realistic tilt for the scanners, not motor dynamics:

- commanded horizontal acceleration -> desired thrust direction (for the current yaw) -> desired
  roll and pitch, tilt limited -> first-order attitude response (`tilt_tau_s`);
- vertical velocity command -> vertical acceleration (P gain, limited) -> first-order lag
  (`thrust_tau_s`); or a vertical acceleration command straight into that lag;
- yaw -> first-order response, rate-limited (`yaw_rate_max`);
- thrust along the tilted body z, linear drag against the air (so wind is a force), an optional
  seeded turbulence force, gravity, ground contact.

Time: `advance(now)` integrates fixed steps of `dt` (default 1/250 s) up to `now`; the vehicle is a
Device for the EventLoop and never reads the wall clock. Same inputs and seed give the same states.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from emulators.loop import LoopDevice

G = 9.80665


def _clip(x: float, lo: float, hi: float) -> float:
    """np.clip of one scalar (NaN stays NaN)."""
    return lo if x < lo else hi if x > hi else x


def wrap_pi(a: float) -> float:
    """An angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class AirframeParams:
    """Figures of a small indoor quadrotor. The model is per unit mass (accelerations, drag per
    mass); the mass itself turns an impulse into a change of velocity."""

    mass_kg: float = 1.5
    dt: float = 1.0 / 250.0
    tilt_tau_s: float = 0.1  # attitude response time constant
    tilt_max_rad: float = math.radians(35.0)
    thrust_tau_s: float = 0.05  # vertical acceleration lag
    vz_gain: float = 4.0  # vertical velocity loop (1/s), like MPC_Z_VEL_P_ACC
    vz_int_gain: float = 2.0  # its integral (1/s^2), like MPC_Z_VEL_I_ACC: no droop from drag
    az_max: float = 4.0  # vertical acceleration limit (m/s^2) either way
    yaw_tau_s: float = 0.2
    yaw_rate_max: float = math.radians(120.0)
    drag_per_s: float = 0.3  # linear drag coefficient / mass
    turbulence_std: float = 0.0  # m/s^2, white force noise from the seed
    history_s: float = 2.0  # how far back pose_at can look
    motors: int = 4


@dataclass
class Command:
    """What the autopilot's outer loops ask of the inner loop (world ENU)."""

    accel_xy: tuple[float, float] = (0.0, 0.0)
    vz: float | None = 0.0  # vertical velocity (up); used when az is None
    az: float | None = None  # vertical acceleration (up), bypasses the velocity loop
    yaw: float | None = None  # ENU yaw target; None keeps the current heading
    thrust_on: bool = False  # motors spinning (armed); off = free fall / resting


@dataclass
class VehicleState:
    """The true state at one instant (world ENU, body FLU)."""

    t: float = 0.0
    pos: np.ndarray = field(default_factory=lambda: np.zeros(3))
    vel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acc: np.ndarray = field(default_factory=lambda: np.zeros(3))
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    rates: np.ndarray = field(default_factory=lambda: np.zeros(3))  # body p, q, r (FLU)
    az_actual: float = 0.0  # vertical acceleration the thrust lag has reached
    on_ground: bool = True
    landed: bool = True
    crashed: str | None = None

    def copy(self) -> VehicleState:
        return VehicleState(self.t, self.pos.copy(), self.vel.copy(), self.acc.copy(), self.roll,
                            self.pitch, self.yaw, self.rates.copy(), self.az_actual,
                            self.on_ground, self.landed, self.crashed)


class Planned(Protocol):
    """Steps computed ahead (emulators/pixhawk/ahead.py): `take()` applies the next one, outer
    loop included, or says there is none."""

    def take(self) -> bool: ...


class Vehicle(LoopDevice):
    """The plant. Deterministic; driven by simulated time only."""

    def __init__(
        self,
        start: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
        params: AirframeParams | None = None,
        seed: int = 0,
        collision: Callable[[np.ndarray], object | None] | None = None,
        t0: float = 0.0,
    ) -> None:
        """`start` is x, y, z (m, ENU) and yaw (rad, ENU); `t0` the simulated start time."""
        self.p = params or AirframeParams()
        self.rng = np.random.default_rng(seed)
        # Harness: world ENU position -> what was hit (anything whose str() names it) or None.
        self.collision = collision
        self.on_crash: Callable[[str, float], None] | None = None  # (what, sim time), once
        self.pre_step: Callable[[float], None] | None = None  # autopilot outer loop, each step
        self.on_step: Callable[[VehicleState], None] | None = None  # after each step (recorder)
        self.ahead: Planned | None = None  # steps computed ahead, taken before stepping here
        # The world `collision` tests against, packed for the compiled kernels (an object whose
        # `address` the kernel reads, radius, height): planned steps are taken only when they
        # end clear of it by a margin.
        self.clearance_world: tuple[object, float, float] | None = None
        self.command = Command()
        self.wind = np.zeros(3)
        self.motors_failed: set[int] = set()
        x, y, z, yaw = start
        self.state = VehicleState(pos=np.array([x, y, z], float), yaw=wrap_pi(yaw))
        self.ground_z = 0.0
        self._steps = 0
        self._vz_int = 0.0
        self._t0 = t0
        self.state.t = t0
        n = int(round(self.p.history_s / self.p.dt)) + 2
        self._hist: deque[tuple[float, ...]] = deque(maxlen=n)
        # Steps in the history whose yaw jumps by pi or more (np.unwrap's `discont`, NaN too):
        # while there are none, unwrapping the history changes nothing.
        self._wraps = 0
        self._record()

    @property
    def ground_z(self) -> float:
        """Height of the floor (m, ENU). Setting it re-evaluates ground contact at once."""
        return self._ground_z

    @ground_z.setter
    def ground_z(self, z: float) -> None:
        self._ground_z = float(z)
        self.state.on_ground = bool(self.state.pos[2] <= self._ground_z + 1e-6)
        self.state.landed = self.state.on_ground and not self.command.thrust_on

    # --- harness hooks ---------------------------------------------------------------------

    def push(self, impulse_ns: tuple[float, float, float]) -> None:
        """An impulse (N s, ENU), such as a person's push or a bump: a velocity change of the
        impulse over the mass, at once."""
        m = self.p.mass_kg
        self.shove((impulse_ns[0] / m, impulse_ns[1] / m, impulse_ns[2] / m))

    def shove(self, dv: tuple[float, float, float]) -> None:
        """Add `dv` (m/s, ENU) to the velocity at once."""
        self.state.vel = self.state.vel + np.asarray(dv, float)
        if dv[2] > 0 or (self.state.on_ground and np.hypot(dv[0], dv[1]) > 0):
            self.state.on_ground = self.state.pos[2] <= self.ground_z + 1e-6 and dv[2] <= 0

    def force_yaw(self, yaw: float) -> None:
        """Set the true heading (rad, ENU) at once, as if the vehicle were turned by hand."""
        self.state.yaw = wrap_pi(yaw)
        self._pop_record()  # the pose at this instant is the new one
        self._record()

    def set_wind(self, wind: tuple[float, float, float]) -> None:
        """Air velocity (m/s, ENU). Drag acts on the velocity relative to it, so it pushes."""
        self.wind = np.asarray(wind, float)

    # --- queries -----------------------------------------------------------------------------

    @property
    def t(self) -> float:
        return self.state.t

    def pose(self) -> np.ndarray:
        """The current pose: x, y, z, roll, pitch, yaw (world ENU, body FLU)."""
        s = self.state
        return np.array([*s.pos, s.roll, s.pitch, s.yaw])

    def pose_at(self, times: np.ndarray) -> np.ndarray:
        """Poses (N, 6) interpolated linearly at `times` within the recent history (clamped at
        its ends). Yaw is interpolated unwrapped, so a crossing of +-pi does not sweep back."""
        times = np.atleast_1d(np.asarray(times, float))
        h = self.recent_rows(float(times.min())) if len(times) else None
        if h is not None:
            out = np.empty((len(times), 6))
            for k in range(5):
                out[:, k] = np.interp(times, h[:, 0], h[:, 1 + k])
            out[:, 5] = (np.interp(times, h[:, 0], h[:, 6]) + np.pi) % (2 * np.pi) - np.pi
            return out
        h = np.array(self._hist)
        if len(h) == 1:
            return np.repeat(h[:, 1:], len(times), axis=0)
        out = np.empty((len(times), 6))
        for k in range(5):
            out[:, k] = np.interp(times, h[:, 0], h[:, 1 + k])
        yaw = np.unwrap(h[:, 6])
        out[:, 5] = (np.interp(times, h[:, 0], yaw) + np.pi) % (2 * np.pi) - np.pi
        return out

    def recent_rows(self, t_lo: float) -> np.ndarray | None:
        """The history rows (t, x, y, z, roll, pitch, yaw; at least two) from the last at or
        before `t_lo` on, when interpolating them is `pose_at` for every time from `t_lo`:
        only the steps around a time matter to a linear interpolation (the two that bracket it,
        or the ends it is clamped to), and with no jump of pi in the history unwrapping changes
        nothing. None when there is such a jump or a single row."""
        hist = self._hist
        if self._wraps != 0 or len(hist) < 2:
            return None
        rows = []
        for row in reversed(hist):
            rows.append(row)
            if row[0] <= t_lo and len(rows) > 1:
                break
        rows.reverse()
        return np.array(rows)

    # --- Device protocol ---------------------------------------------------------------------

    def next_event_time(self) -> float | None:
        return self._t0 + (self._steps + 1) * self.p.dt

    def advance(self, now: float) -> None:
        while self.next_event_time() <= now + 1e-9:
            if self.ahead is not None and self.ahead.take():
                continue
            if self.pre_step is not None:
                self.pre_step(self.state.t)
            self.step()

    def run_before(self, limit: float) -> tuple[int, float]:
        """`advance` at each planned step due before `limit`, in one call (a lockstep batch's
        `Runner`, emulators/instants.py): (steps taken, the last one's time)."""
        taken, last, ahead = 0, math.nan, self.ahead
        while ahead is not None and (t := self.next_event_time()) < limit and ahead.take():
            taken, last = taken + 1, t
        return taken, last

    # --- dynamics ------------------------------------------------------------------------------

    def _thrust_fraction(self) -> float:
        if not self.command.thrust_on or self.state.crashed:
            return 0.0
        return self.motor_fraction()

    def motor_fraction(self) -> float:
        """The share of the thrust the working motors give."""
        failed = self.motors_failed
        if not failed:
            return 1.0  # motors / motors
        working = self.p.motors - len(failed & set(range(1, self.p.motors + 1)))
        return working / self.p.motors

    def step(self) -> None:
        """One fixed step of `dt` (semi-implicit Euler).

        Plain floats, not 3-vectors: the same IEEE operations in the same order as the vector
        form (each component on its own), at a fraction of the cost at 250 Hz."""
        p, s, c = self.p, self.state, self.command
        dt = p.dt
        thrust_frac = self._thrust_fraction()
        powered = thrust_frac > 0.0
        vx, vy, vz = s.vel.tolist()

        # Vertical: velocity loop -> acceleration target -> lag.
        if c.az is not None:
            az_target = c.az
            self._vz_int = 0.0
        else:
            err = (c.vz or 0.0) - vz
            az_target = p.vz_gain * err + p.vz_int_gain * self._vz_int
            if abs(az_target) < p.az_max and not s.landed:
                self._vz_int += err * dt  # anti-windup: hold the integral while saturated
        az_target = float(_clip(az_target, -p.az_max, p.az_max))
        if not powered:
            az_target = -G  # no thrust: the lag below lets the thrust decay, not vanish
            self._vz_int = 0.0
        s.az_actual += (az_target - s.az_actual) * min(1.0, dt / p.thrust_tau_s)

        # Horizontal acceleration -> desired thrust direction, tilt-limited.
        ax, ay = (float(v) for v in c.accel_xy) if powered and not s.landed else (0.0, 0.0)
        cy, sy = math.cos(s.yaw), math.sin(s.yaw)
        a_f = cy * ax + sy * ay  # forward, in the heading frame
        a_l = -sy * ax + cy * ay  # left
        t_z = max(G + s.az_actual, 0.5)
        horiz = math.hypot(a_f, a_l)
        max_h = t_z * math.tan(p.tilt_max_rad)
        if horiz > max_h:
            a_f, a_l = a_f * max_h / horiz, a_l * max_h / horiz
        n = math.sqrt(a_f * a_f + a_l * a_l + t_z * t_z)
        roll_d = math.asin(max(-1.0, min(1.0, -a_l / n)))
        pitch_d = math.atan2(a_f, t_z)

        # Yaw target: rate-limited first order.
        yaw_rate = 0.0
        if c.yaw is not None and powered and not s.landed:
            yaw_rate = wrap_pi(c.yaw - s.yaw) / p.yaw_tau_s
            yaw_rate = float(_clip(yaw_rate, -p.yaw_rate_max, p.yaw_rate_max))

        k = min(1.0, dt / p.tilt_tau_s)
        roll_rate = (roll_d - s.roll) * k / dt
        pitch_rate = (pitch_d - s.pitch) * k / dt
        s.roll += roll_rate * dt
        s.pitch += pitch_rate * dt
        s.yaw = wrap_pi(s.yaw + yaw_rate * dt)
        s.rates = np.array([roll_rate, pitch_rate, yaw_rate])  # small-angle body rates

        # Thrust along body z, sized so the vertical component gives az_actual at this tilt.
        cr, sr = math.cos(s.roll), math.sin(s.roll)
        cp, sp = math.cos(s.pitch), math.sin(s.pitch)
        cy, sy = math.cos(s.yaw), math.sin(s.yaw)
        bx, by, bz = cr * sp * cy + sr * sy, cr * sp * sy - sr * cy, cr * cp
        thrust = max(0.0, (G + s.az_actual) / max(bz, 0.2)) * thrust_frac if powered else 0.0
        wx, wy, wz = self.wind.tolist()
        drag = p.drag_per_s
        accx = thrust * bx - drag * (vx - wx)
        accy = thrust * by - drag * (vy - wy)
        accz = thrust * bz - drag * (vz - wz)
        accz -= G
        if p.turbulence_std > 0:
            tx, ty, tz = self.rng.normal(0.0, p.turbulence_std, 3).tolist()
            accx += tx
            accy += ty
            accz += tz

        vx = vx + accx * dt
        vy = vy + accy * dt
        vz = vz + accz * dt
        qx, qy, qz = s.pos.tolist()
        px = qx + vx * dt
        py = qy + vy * dt
        pz = qz + vz * dt
        # Ground contact: the floor pushes back; resting on it there is no sliding.
        ground = self.ground_z
        if pz <= ground:
            pz = ground
            if vz < 0:
                vz = 0.0
            s.on_ground = True
        elif pz > ground + 1e-4:
            s.on_ground = False
        lifting = powered and thrust * bz > G
        s.landed = s.on_ground and not lifting
        if s.landed:
            vx = vy = vz = 0.0
            accx = accy = accz = 0.0
            s.roll *= 1.0 - k  # the gear levels the airframe on the floor
            s.pitch *= 1.0 - k
        s.acc = np.array([accx, accy, accz])
        s.vel = np.array([vx, vy, vz])
        s.pos = np.array([px, py, pz])

        self._steps += 1
        s.t = self._t0 + self._steps * dt
        if self.collision is not None and s.crashed is None:
            hit = self.collision(s.pos.copy())
            if hit is not None:
                s.crashed = str(hit)
                if self.on_crash is not None:
                    self.on_crash(s.crashed, s.t)
        self._record_xyz(s.t, px, py, pz)
        if self.on_step is not None:
            self.on_step(s)

    def _record(self) -> None:
        s = self.state
        self._record_xyz(s.t, float(s.pos[0]), float(s.pos[1]), float(s.pos[2]))

    def _record_xyz(self, t: float, x: float, y: float, z: float) -> None:
        s = self.state
        h = self._hist
        if len(h) == h.maxlen and len(h) >= 2 and not abs(h[1][6] - h[0][6]) < math.pi:
            self._wraps -= 1  # the oldest step leaves the history
        if h and not abs(s.yaw - h[-1][6]) < math.pi:
            self._wraps += 1
        h.append((t, x, y, z, s.roll, s.pitch, s.yaw))

    def _pop_record(self) -> None:
        h = self._hist
        if len(h) >= 2 and not abs(h[-1][6] - h[-2][6]) < math.pi:
            self._wraps -= 1
        h.pop()

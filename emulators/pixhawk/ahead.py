"""The plant's next steps, with the autopilot's outer loop before each, computed ahead in one
call of the compiled kernel (`compiled.plant_run`) while nothing can change what they compute.

Within a lockstep batch (`EventLoop.batch_while_alone`) no bytes are read and no fault fires:
the setpoint, the mode, arming, the estimator's frame, the parameters, the wind and the motors
stay as they are, and the other members (the autopilot's streams, the truth sampler) only read
the state. So the loop calls `plan(horizon)` when a batch starts, which computes the steps due
before `horizon` while the outer loop stays on its fast path (armed, in the air, a setpoint
that does not follow the state, no failsafe due, the step clear of every wall by a margin), and
`plan(None)` when the batch ends, which forgets the steps not taken. The vehicle takes one
planned step per event (`take`): the state, the controller's integrals and the command the
Python step would have left, bit for bit (tests/pixhawk/test_plant_kernel.py), and the Python
step runs for every step not planned. Without the compiled kernels nothing is planned.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from emulators import compiled
from emulators.pixhawk import modes
from emulators.pixhawk.context import Autopilot
from emulators.pixhawk.control import Setpoint
from emulators.pixhawk.vehicle import Command, G

MAX_STEPS = 64  # a batch with no later event still comes back to the loop this often


class Ahead:
    """The planned steps of one stub's vehicle (the vehicle's `ahead`)."""

    def __init__(self, stub: Autopilot, outer_loop: Callable[[float], None]) -> None:
        """`outer_loop` is the stub's own per-step outer loop: planned steps stand for it only
        while it is the vehicle's `pre_step`."""
        self.stub = stub
        self.outer_loop = outer_loop
        self._arr = np.empty((0, compiled.PLANT_ROW))
        self._rows: list[list[float]] = []
        self._next = 0
        self._first_step = 0  # the vehicle's step count the first planned row follows

    def plan(self, horizon: float | None) -> None:
        """Plan the steps due before `horizon` (simulated seconds), or forget them (None)."""
        self._rows, self._next = [], 0
        if horizon is None or not compiled.available():
            return
        v = self.stub.vehicle
        n, t0, dt, k = 0, v._t0, v.p.dt, v._steps
        while n < MAX_STEPS and t0 + (k + n + 1) * dt < horizon:
            n += 1
        if n == 0:
            return
        fixed = plant_inputs(self.stub) if v.pre_step == self.outer_loop else None
        if fixed is None:
            return
        world = v.clearance_world
        if v.collision is not None and world is None:
            return  # a collision test the kernel cannot stand in for
        packed, radius, height = world if world is not None else (None, 0.0, 0.0)
        address = getattr(packed, "address", None)
        state = state_of(self.stub)
        self._arr = compiled.plant_run(fixed, state, address, radius, height, n)
        self._rows = self._arr.tolist()
        self._first_step = k

    def take(self) -> bool:
        """Apply the next planned step to the vehicle, the controller and the autopilot; False
        when there is none (the vehicle then steps in Python)."""
        i = self._next
        stub = self.stub
        v = stub.vehicle
        if i >= len(self._rows) or v._steps != self._first_step + i:
            return False
        self._next = i + 1
        r, a = self._rows[i], self._arr[i]
        s = v.state
        s.t = r[0]
        s.pos, s.vel, s.acc = a[1:4], a[4:7], a[7:10]
        s.roll, s.pitch, s.yaw = r[10], r[11], r[12]
        s.rates = a[13:16]
        s.az_actual, s.on_ground, s.landed = r[16], r[17] != 0.0, r[18] != 0.0
        v._vz_int = r[19]
        ctl = stub.controller
        ctl._vel_int[0], ctl._vel_int[1] = r[20], r[21]
        ctl._yaw_sp = r[22]
        az_mode = r[27] != 0.0
        v.command = Command(accel_xy=(r[23], r[24]), vz=None if az_mode else r[25],
                            az=r[26] if az_mode else None, yaw=r[28], thrust_on=True)
        v._steps += 1
        v._record_xyz(r[0], r[1], r[2], r[3])
        # What the outer loop's failsafes do on this path: nothing but note the flight.
        stub.was_airborne = True
        stub.landed_since = stub.pos_lost_since = None
        return True


def fast_setpoint(stub: Autopilot) -> Setpoint | None:
    """The setpoint `flight.active_setpoint` would give at every step ahead, when it does not
    follow the state (a take-off, a landing, a hold not yet captured do: None)."""
    mode = (stub.main_mode, stub.sub_mode)
    if mode == (modes.OFFBOARD, 0) and stub.setpoint is not None:
        return stub.setpoint
    if mode in ((modes.AUTO, modes.AUTO_LAND), (modes.AUTO, modes.AUTO_TAKEOFF)):
        return None
    return stub.hold_target


def plant_inputs(stub: Autopilot) -> compiled.PlantC | None:
    """What stays fixed over the steps ahead, or None when the outer loop is off its fast path
    (disarmed, on the ground, a delayed vision sample to fuse, turbulence, a position that is
    not valid, offboard setpoints that never came, someone watching every step)."""
    v = stub.vehicle
    s = v.state
    est = stub.estimator
    p = v.p
    if (not stub.armed or s.landed or s.crashed or est.delayed_pending or p.turbulence_std > 0
            or v.on_step is not None):
        return None
    sp = fast_setpoint(stub)
    if sp is None:
        return None
    offboard = (stub.main_mode, stub.sub_mode) == (modes.OFFBOARD, 0)
    if offboard and stub.last_setpoint_t is None:
        return None
    vision = est.source != "truth"
    if vision and (est.last_fused is None or not est.ev_ctrl & 1):
        return None
    P = stub.params
    amax = min(float(P["MPC_ACC_HOR"]), G * math.tan(math.radians(float(P["MPC_TILTMAX_AIR"]))))
    return compiled.PlantC(
        p.dt, v._t0, p.tilt_tau_s, p.tilt_max_rad, p.thrust_tau_s, p.vz_gain, p.vz_int_gain,
        p.az_max, p.yaw_tau_s, p.yaw_rate_max, p.drag_per_s, v.motor_fraction(),
        tuple(v.wind.tolist()), v.ground_z,
        tuple(float(x) for x in sp.pos), tuple(float(x) for x in sp.vel),
        tuple(float(x) for x in sp.acc), float(sp.yaw), float(sp.yaw_rate),
        float(P["MPC_XY_P"]), float(P["MPC_XY_CRUISE"]), float(P["MPC_XY_VEL_MAX"]),
        float(P["MPC_XY_VEL_P_ACC"]), float(P["MPC_XY_VEL_I_ACC"]), amax, float(P["MPC_Z_P"]),
        float(P["MPC_Z_VEL_MAX_UP"]), float(P["MPC_Z_VEL_MAX_DN"]), est.delta,
        tuple(est.t_off.tolist()), offboard,
        stub.last_setpoint_t if offboard else 0.0, float(P["COM_OF_LOSS_T"]), vision,
        est.last_fused if vision else 0.0)


def state_of(stub: Autopilot) -> compiled.StateC:
    """The vehicle's and the controller's state as the kernel steps on it."""
    v = stub.vehicle
    s = v.state
    ctl = stub.controller
    yaw_sp = ctl._yaw_sp
    return compiled.StateC(
        v._steps, s.t, tuple(s.pos.tolist()), tuple(s.vel.tolist()), tuple(s.acc.tolist()),
        s.roll, s.pitch, s.yaw, tuple(s.rates.tolist()), s.az_actual, float(s.on_ground),
        float(s.landed), v._vz_int, tuple(ctl._vel_int.tolist()),
        0.0 if yaw_sp is None else yaw_sp, 0.0 if yaw_sp is None else 1.0)

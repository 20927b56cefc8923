"""The autopilot's outer loop, run before every physics step: the active setpoint for the
mode, PX4's failsafes, and the command handed to the plant.

Modes: OFFBOARD tracks the client's setpoint; AUTO.LOITER and POSCTL (no sticks here) hold the
position and heading captured on entry; AUTO.TAKEOFF climbs to MIS_TAKEOFF_ALT above home at up
to MPC_TKO_SPEED, then holds (AUTO.LOITER) as PX4 does; AUTO.LAND descends at MPC_LAND_SPEED,
holding position if it has one, level otherwise. Failsafes: offboard setpoints older than
COM_OF_LOSS_T -> HOLD (or LAND per COM_OBL_RC_ACT, or without position); local position lost in
flight for COM_POS_FS_DELAY -> LAND; auto-disarm COM_DISARM_LAND after landing and
COM_DISARM_PRFLT after arming without takeoff; a crash disarms. The controller's output, in the
estimate's NED frame, is rotated into the true frame and converted to ENU here (stub docstring).
"""

from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from emulators.pixhawk import modes
from emulators.pixhawk.context import Autopilot
from emulators.pixhawk.control import Setpoint
from emulators.pixhawk.frames import yaw_ned_to_enu
from emulators.pixhawk.vehicle import Command

M = mavlink
TAKEOFF_DONE_M = 0.1  # takeoff completes this close to its target height (then AUTO.LOITER)
OBL_ACT_LAND = 4  # COM_OBL_RC_ACT value for "land"; every other value holds (no RC to fall to)


def control_step(stub: Autopilot, t: float) -> None:
    if stub.estimator.delayed_pending:
        p_true, yaw_true = stub.true_ned()
        stub.estimator.poll(t, p_true, yaw_true)
    failsafes(stub, t)
    v = stub.vehicle
    if not stub.armed:
        v.command = Command(thrust_on=False)
        return
    sp = active_setpoint(stub, t)
    if v.state.landed:
        stub.controller.reset_integral()
    p, vel = stub.estimated_state()
    out = stub.controller.update(sp, p, vel, stub.estimated_yaw(), v.p.dt)
    north, east = stub.estimator.acc_to_true(float(out.acc_xy[0]), float(out.acc_xy[1]))
    v.command = Command(
        accel_xy=(east, north),  # NED -> ENU
        vz=None if out.vz is None else -out.vz,
        az=None if out.az is None else -out.az,
        yaw=yaw_ned_to_enu(stub.estimator.yaw_to_true(out.yaw)),
        thrust_on=True,
    )


def active_setpoint(stub: Autopilot, t: float) -> Setpoint:
    mode = (stub.main_mode, stub.sub_mode)
    pos_ok = stub.estimator.position_valid(t)
    hold = stub.hold_target or Setpoint.hold(stub.estimated_position()[0], stub.estimated_yaw())
    if mode == (modes.OFFBOARD, 0) and stub.setpoint is not None:
        return stub.setpoint
    if mode == (modes.AUTO, modes.AUTO_LAND) or not pos_ok:
        land_speed = float(stub.params["MPC_LAND_SPEED"])
        sp = Setpoint(vel=np.array([np.nan, np.nan, land_speed]), yaw=hold.yaw)
        if pos_ok:
            sp.pos[:2] = hold.pos[:2]
        else:
            sp.acc[:2] = 0.0  # no position: level attitude, descend (PX4 "land blind")
        return sp
    if mode == (modes.AUTO, modes.AUTO_TAKEOFF):
        home_z = stub.home[2] if stub.home is not None else hold.pos[2]
        target = home_z - float(stub.params["MIS_TAKEOFF_ALT"])
        p, _ = stub.estimated_position()
        vz = float(np.clip(float(stub.params["MPC_Z_P"]) * (target - p[2]),
                           -float(stub.params["MPC_TKO_SPEED"]), 1.0))
        sp = Setpoint(pos=np.array([hold.pos[0], hold.pos[1], np.nan]),
                      vel=np.array([np.nan, np.nan, vz]), yaw=hold.yaw)
        return sp
    return hold  # AUTO.LOITER, POSCTL (no sticks: hold), OFFBOARD before any setpoint


def failsafes(stub: Autopilot, t: float) -> None:
    s = stub.vehicle.state
    mode = (stub.main_mode, stub.sub_mode)
    if stub.armed and not s.landed:
        stub.was_airborne = True
    # Offboard loss (COM_OF_LOSS_T), PX4's default action HOLD (or LAND without position).
    if mode == (modes.OFFBOARD, 0) and not stub.offboard_signal_fresh(t):
        land = int(stub.params["COM_OBL_RC_ACT"]) == OBL_ACT_LAND
        if stub.armed and stub.estimator.position_valid(t) and not s.landed and not land:
            stub.statustext(M.MAV_SEVERITY_CRITICAL,
                            "Failsafe: offboard signal lost, switching to Hold", t)
            stub.set_mode(modes.AUTO, modes.AUTO_LOITER, t, "offboard lost")
        elif stub.armed and not s.landed:
            stub.statustext(M.MAV_SEVERITY_CRITICAL,
                            "Failsafe: offboard signal lost, landing", t)
            stub.set_mode(modes.AUTO, modes.AUTO_LAND, t, "offboard lost")
        else:
            stub.set_mode(modes.AUTO, modes.AUTO_LOITER, t, "offboard lost")
    # Position loss in flight -> LAND after COM_POS_FS_DELAY.
    if stub.armed and not s.landed and not stub.estimator.position_valid(t):
        if stub.pos_lost_since is None:
            stub.pos_lost_since = t
        if (t - stub.pos_lost_since >= float(stub.params["COM_POS_FS_DELAY"])
                and mode != (modes.AUTO, modes.AUTO_LAND)):
            stub.statustext(M.MAV_SEVERITY_CRITICAL,
                            "Failsafe: no local position, landing", t)
            stub.set_mode(modes.AUTO, modes.AUTO_LAND, t, "local position lost")
    else:
        stub.pos_lost_since = None
    # Takeoff complete -> AUTO.LOITER, as PX4's takeoff does.
    if mode == (modes.AUTO, modes.AUTO_TAKEOFF) and stub.home is not None:
        p, _ = stub.estimated_position()
        if abs(p[2] - (stub.home[2] - float(stub.params["MIS_TAKEOFF_ALT"]))) < TAKEOFF_DONE_M:
            stub.set_mode(modes.AUTO, modes.AUTO_LOITER, t, "takeoff done")
            stub.hold_target = Setpoint.hold(p, stub.estimated_yaw())
    # Auto-disarm: after landing (COM_DISARM_LAND) or when never taking off (COM_DISARM_PRFLT).
    if stub.armed:
        if s.landed:
            stub.landed_since = stub.landed_since if stub.landed_since is not None else t
        else:
            stub.landed_since = None
        land_t = float(stub.params["COM_DISARM_LAND"])
        pre_t = float(stub.params["COM_DISARM_PRFLT"])
        if (stub.was_airborne and stub.landed_since is not None and land_t > 0
                and t - stub.landed_since >= land_t):
            stub.statustext(M.MAV_SEVERITY_INFO, "Disarmed by landing", t)
            stub.set_armed(False, t, "landed")
        elif (not stub.was_airborne and stub.armed_at is not None and pre_t > 0
              and t - stub.armed_at >= pre_t and mode != (modes.AUTO, modes.AUTO_TAKEOFF)):
            stub.statustext(M.MAV_SEVERITY_INFO, "Disarmed: no takeoff after arming", t)
            stub.set_armed(False, t, "preflight timeout")
        if s.crashed and stub.armed:
            stub.statustext(M.MAV_SEVERITY_EMERGENCY, f"Crash detected: {s.crashed}"[:50], t)
            stub.set_armed(False, t, "crash")

"""The PX4-like Pixhawk stub: MAVLink on every link, modes, failsafes, and the vehicle it flies.

What a client sees is PX4 (docs/MAVLINK.md has the evidence for each rule): sysid 1 / compid 1,
a PX4-shaped HEARTBEAT at 1 Hz plus one at once for each new peer and on every mode or arming
change, streams per link, a COMMAND_ACK for every command, PX4's bytewise parameters.

Frames, and why the controller acts on the estimate. Outside this package the harness speaks
world ENU; MAVLink speaks local NED. With position source `vision` the local NED frame *is* the
navigator's map frame, because the only position the autopilot knows is the navigator's estimate
(`estimator.py`). Setpoints arrive in that frame too. The stub therefore does what PX4 does: the
position controller runs on the estimated state (position error = setpoint - estimated position,
velocity error against the estimated velocity), and its acceleration output, expressed in the
estimate's frame, reaches the inner loop through the attitude the autopilot *believes*. The
inner loop tilts the real airframe relative to its real heading, so an acceleration the autopilot
means along estimate-north comes out along true-north rotated by (true yaw - estimated yaw) =
-delta. Acceleration setpoints (the navigator's type_mask 2335) get exactly that rotation and no
position feedback; yaw setpoints are shifted by -delta. If the estimate is perfect the two frames
differ by a fixed rigid transform and the vehicle goes where the navigator means; if it drifts,
the vehicle drifts with it, as a real vehicle would. With source `truth` delta = 0 and local NED is
the world converted at the boundary (`frames.py`), like SITL with a perfect sensor.

Time: everything is stamped with simulated time given by the event loop (`advance`, `on_ready`);
time_boot_ms is simulated milliseconds since the start. Call `attach(loop)` to add the vehicle,
the links, the stub and the links' filters to an EventLoop (in that order, so each step's
physics runs first). A `companion_filter` (e.g. `impairment.LinkImpairment`) sees every byte of
the companion link both ways; the link's tap records what is on the wire, after the filter.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable

os.environ.setdefault("MAVLINK20", "1")  # before any pymavlink.mavutil import (docs/MAVLINK.md 9.1)

import numpy as np  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from emulators.loop import Device, EventLoop, LoopDevice  # noqa: E402
from emulators.pixhawk import dispatch, flight, modes, streams  # noqa: E402
from emulators.pixhawk.ahead import Ahead  # noqa: E402
from emulators.pixhawk.control import PositionController, Setpoint  # noqa: E402
from emulators.pixhawk.estimator import VisionEstimator  # noqa: E402
from emulators.pixhawk.failures import FailureState  # noqa: E402
from emulators.pixhawk.frames import (  # noqa: E402
    enu_to_ned,
    yaw_enu_to_ned,
)
from emulators.pixhawk.framing import Fields, framer  # noqa: E402
from emulators.pixhawk.links import Link, LinkFilter, Tap, make_link  # noqa: E402
from emulators.pixhawk.linkstate import COMPID, SYSID, Counters, LinkState  # noqa: E402
from emulators.pixhawk.params import ParamTable, encode_value  # noqa: E402
from emulators.pixhawk.vehicle import Vehicle  # noqa: E402

M = mavlink
HEARTBEAT_PERIOD_S = 1.0


class PixhawkStub(LoopDevice):
    """See the module docstring. Not thread safe: one event loop drives it."""

    def __init__(
        self,
        vehicle: Vehicle | None = None,
        *,
        companion: str | Link | None = None,
        gcs: str | Link | None = None,
        position_source: str = "vision",
        params: dict[str, float | int] | None = None,
        on_companion_message: Callable[[mavlink.MAVLink_message, float], None] | None = None,
        tap: Tap | dict[str, Tap] | None = None,
        companion_filter: LinkFilter | None = None,
        seed: int = 0,
        start_time: float = 0.0,
        has_gyro: bool = True,
    ) -> None:
        self.vehicle = vehicle or Vehicle(seed=seed, t0=start_time)
        # Without a gyro (a log replayed with no IMU or odometry) the stub says so as an
        # autopilot without one would: no 3D_GYRO in SYS_STATUS, NaN rates (docs/CONTRACT.md).
        self.has_gyro = has_gyro
        self.params = ParamTable(params)
        self.estimator = VisionEstimator(position_source)
        self.estimator.ev_ctrl = int(self.params["EKF2_EV_CTRL"])
        self.controller = PositionController(self.params)
        self.failures = FailureState(seed)
        self.counters = Counters()
        self.on_companion_message = on_companion_message
        self.statustexts: list[tuple[float, int, str]] = []
        self.last_handler_error = ""
        self.events: list[tuple[float, str]] = []  # mode/arming/failsafe history for the harness
        self.now = start_time
        self.t_boot = start_time
        self.links: list[LinkState] = []
        for spec, kind, rates in ((companion, "companion", streams.COMPANION_RATES_HZ),
                                  (gcs, "gcs", streams.GCS_RATES_HZ)):
            if spec is None:
                continue
            link_tap = tap.get(kind) if isinstance(tap, dict) else tap
            link = make_link(spec, tap=link_tap) if isinstance(spec, str) else spec
            self.add_link(link, kind, rates, companion_filter if kind == "companion" else None)
        # Autopilot state.
        self.armed = False
        self.main_mode, self.sub_mode = modes.AUTO, modes.AUTO_LOITER  # PX4 boots in HOLD
        self.setpoint: Setpoint | None = None
        self.last_setpoint_t: float | None = None
        self.hold_target: Setpoint | None = None
        self.home: np.ndarray | None = None  # x, y, z, yaw (NED, estimate frame)
        self.armed_at: float | None = None
        self.was_airborne = False
        self.landed_since: float | None = None
        self.pos_lost_since: float | None = None
        self._next_heartbeat = start_time
        self.vehicle.pre_step = self._control_step
        self.ahead = Ahead(self, self._control_step)  # `plan` for the loop's batches
        self.vehicle.ahead = self.ahead
        self.closed = False
        # Fault hooks for the harness: a constant error in the roll and pitch the companion sees
        # (a miscalibrated IMU, radians), and a time until which OFFBOARD requests are refused.
        self.attitude_bias = (0.0, 0.0)
        self.reject_offboard_until = -math.inf
        if position_source == "truth":
            self.set_home()

    # --- composition ---------------------------------------------------------------------------

    def add_link(self, link: Link, kind: str, rates: dict[int, float] | None = None,
                 filter: LinkFilter | None = None) -> LinkState:
        """Serve `link`; with `filter`, every byte each way passes through it (`LinkFilter`)."""
        rates = rates if rates is not None else (
            streams.COMPANION_RATES_HZ if kind == "companion" else streams.GCS_RATES_HZ)
        lk = LinkState(link, kind, rates, self.now, filter)

        def deliver(data: bytes, now: float) -> None:
            self.on_bytes(lk, data, now)

        if filter is None:
            link.on_bytes = deliver
        else:
            link.on_bytes = lambda data, now: filter.into(data, now, deliver)
        self.links.append(lk)
        return lk

    def devices(self) -> list[Device]:
        """Everything to add to the EventLoop: physics first, the links' filters last."""
        filters = [lk.filter for lk in self.links if lk.filter is not None]
        return [self.vehicle, *[lk.link for lk in self.links], self, *filters]

    def attach(self, loop: EventLoop) -> None:
        for d in self.devices():
            loop.add(d)

    def describe(self) -> dict:
        return {lk.kind: lk.link.describe() for lk in self.links}

    def close(self) -> None:
        for lk in self.links:
            lk.link.close()
        self.closed = True

    # --- time ------------------------------------------------------------------------------------

    def boot_ms(self, now: float) -> int:
        return int(round((now - self.t_boot) * 1000.0))

    # --- Device protocol -------------------------------------------------------------------------

    def next_event_time(self) -> float | None:
        best = self._next_heartbeat
        for lk in self.links:
            t = lk.first_due()
            if t < best:
                best = t
        return best

    def advance(self, now: float) -> None:
        self.now = now
        if now + 1e-9 >= self._next_heartbeat:
            self._next_heartbeat += HEARTBEAT_PERIOD_S
            if self._next_heartbeat <= now:
                self._next_heartbeat = now + HEARTBEAT_PERIOD_S
            self.send_heartbeat(now)
        for lk in self.links:
            for msg_id, due in list(lk.next_due.items()):
                if due > now + 1e-9:
                    continue
                interval = lk.intervals[msg_id]
                nxt = due + interval
                lk.reschedule(msg_id, nxt if nxt > now else now + interval)
                self.send_message(lk, msg_id, now)

    # --- sending -------------------------------------------------------------------------------

    def send(self, lk: LinkState, msg: mavlink.MAVLink_message, now: float) -> None:
        if self.failures.mavlink_off:
            return
        try:
            buf = msg.pack(lk.mav)
        except Exception:  # noqa: BLE001 - a bad field must not stop the autopilot
            return
        lk.mav.seq = (lk.mav.seq + 1) % 256
        lk.tx_counts[msg.get_msgId()] += 1
        lk.transmit(bytes(buf), now)

    def send_fields(self, lk: LinkState, fields: Fields, now: float) -> None:
        """`send` of a message given as its fields, framed without building it (framing.py)."""
        if lk.mav.signing.sign_outgoing:
            self.send(lk, fields.message(), now)
            return
        if self.failures.mavlink_off:
            return
        mav = lk.mav
        try:
            buf = framer(fields.cls).frame(mav.seq, mav.srcSystem, mav.srcComponent, fields.values)
        except Exception:  # noqa: BLE001 - a bad field must not stop the autopilot
            return
        mav.seq = (mav.seq + 1) % 256
        lk.tx_counts[fields.cls.id] += 1
        lk.transmit(buf, now)

    def send_message(self, lk: LinkState, msg_id: int, now: float) -> bool:
        """Build and send one message by id (a stream tick or REQUEST_MESSAGE)."""
        builder = streams.BUILDERS.get(msg_id)
        if builder is None:
            return False
        fields = builder(self, lk, now)
        if fields is None:
            return False
        self.send_fields(lk, fields, now)
        return True

    def heartbeat_message(self, lk: LinkState) -> mavlink.MAVLink_message:
        status = M.MAV_STATE_ACTIVE if self.armed else M.MAV_STATE_STANDBY
        if self.vehicle.state.crashed:
            status = M.MAV_STATE_EMERGENCY
        return lk.mav.heartbeat_encode(
            M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, modes.base_mode(self.main_mode, self.armed),
            modes.custom_mode(self.main_mode, self.sub_mode), status)

    def send_heartbeat(self, now: float, only: LinkState | None = None) -> None:
        for lk in [only] if only is not None else self.links:
            self.send(lk, self.heartbeat_message(lk), now)

    def statustext(self, severity: int, text: str, now: float) -> None:
        self.statustexts.append((now, severity, text))
        for lk in self.links:
            self.send(lk, lk.mav.statustext_encode(severity, text.encode()[:50]), now)

    def send_param(self, lk: LinkState, index: int, now: float) -> None:
        p = self.params.at(index)
        if p is None:
            return
        self.send(lk, lk.mav.param_value_encode(p.name.encode(), encode_value(p), p.type,
                                                len(self.params), index), now)

    # --- receiving -----------------------------------------------------------------------------

    def on_bytes(self, lk: LinkState, data: bytes, now: float) -> None:
        """Bytes that arrived on `lk` (after its filter): parsed and dispatched (dispatch.py)."""
        self.now = max(self.now, now)
        dispatch.on_bytes(self, lk, data, now)

    def handle(self, lk: LinkState, m: mavlink.MAVLink_message, now: float) -> None:
        """Dispatch one valid message (also the entry point for in-process tests)."""
        dispatch.handle(self, lk, m, now)

    def targets_us(self, m: mavlink.MAVLink_message) -> bool:
        ts = getattr(m, "target_system", 0)
        tc = getattr(m, "target_component", 0)
        return ts in (0, SYSID) and tc in (0, COMPID)

    def on_param_changed(self, name: str) -> None:
        if name == "EKF2_EV_CTRL":
            self.estimator.ev_ctrl = int(self.params[name])

    # --- state the streams read ---------------------------------------------------------------

    def true_ned(self) -> tuple[np.ndarray, float]:
        s = self.vehicle.state
        return enu_to_ned(s.pos), yaw_enu_to_ned(s.yaw)

    def estimated_position(self) -> tuple[np.ndarray, np.ndarray]:
        """Local position and velocity (NED) as the autopilot believes them."""
        s = self.vehicle.state
        p = self.estimator.to_estimate(enu_to_ned(s.pos))
        v = self.estimator.vec_to_estimate(enu_to_ned(s.vel))
        return p, v

    def estimated_state(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """`estimated_position()` as plain floats (the outer loop's, every plant step)."""
        s = self.vehicle.state
        x, y, z = s.pos.tolist()
        vx, vy, vz = s.vel.tolist()
        return self.estimator.state_to_estimate((y, x, -z), (vy, vx, -vz))  # ENU -> NED

    def estimated_yaw(self) -> float:
        return self.estimator.yaw_to_estimate(yaw_enu_to_ned(self.vehicle.state.yaw))

    def _rates_frd(self) -> list[float]:
        """`rates_flu_to_frd` of the body rates as plain floats (a negation is exact either
        way): the attitude and IMU streams' at every message."""
        p, q, r = self.vehicle.state.rates.tolist()
        return [p, -q, -r]

    def reported_attitude(self, now: float) -> tuple[float, float, float, list[float]]:
        s = self.vehicle.state
        # attitude_flu_to_frd's roll and pitch (its yaw is the estimate's here).
        roll, pitch = s.roll + self.attitude_bias[0], -s.pitch + self.attitude_bias[1]
        reported = self.failures.corrupt_attitude(roll, pitch, self.estimated_yaw(),
                                                  self._rates_frd())
        if not self.has_gyro:
            return (*reported[:3], [math.nan] * 3)
        return reported

    def reported_imu(self, now: float) -> tuple[list[float], list[float]]:
        s = self.vehicle.state
        acc = streams.specific_force(s.acc, s.roll, s.pitch, s.yaw)
        acc_out, gyro = self.failures.corrupt_imu(acc, self._rates_frd())
        return acc_out, (gyro if self.has_gyro else [math.nan] * 3)

    def landed_state(self) -> int:
        s = self.vehicle.state
        if s.landed:
            return M.MAV_LANDED_STATE_ON_GROUND
        if (self.main_mode, self.sub_mode) == (modes.AUTO, modes.AUTO_LAND):
            return M.MAV_LANDED_STATE_LANDING
        if (self.main_mode, self.sub_mode) == (modes.AUTO, modes.AUTO_TAKEOFF):
            return M.MAV_LANDED_STATE_TAKEOFF
        return M.MAV_LANDED_STATE_IN_AIR

    def arming_blocker(self, now: float) -> str | None:
        """Why PX4's pre-arm checks would fail now, or None."""
        if self.vehicle.state.crashed:
            return "vehicle crashed"
        if not self.estimator.position_valid(now):
            return "no valid local position"
        if not self.has_gyro:
            return "no gyro"
        for unit in ("gyro", "accel"):
            if self.failures.get(unit) is not None:
                return f"{unit} sensor failure"
        return None

    def set_home(self) -> None:
        """Home is where the vehicle is (estimate frame), as PX4 sets it on arming."""
        p, _ = self.estimated_position()
        self.home = np.array([*p, self.estimated_yaw()])

    # --- modes ---------------------------------------------------------------------------------

    def mode_name(self) -> str:
        """PX4's name of the current mode (OFFBOARD, AUTO.LOITER, ...)."""
        return modes.NAMES.get((self.main_mode, self.sub_mode),
                               f"{self.main_mode}.{self.sub_mode}")

    def offboard_signal_fresh(self, now: float) -> bool:
        return (self.last_setpoint_t is not None
                and now < self.last_setpoint_t + float(self.params["COM_OF_LOSS_T"]))

    def set_mode(self, main: int, sub: int, now: float, reason: str = "") -> None:
        if (main, sub) == (self.main_mode, self.sub_mode):
            return
        self.main_mode, self.sub_mode = main, sub
        self.controller.reset()
        if main != modes.OFFBOARD:
            p, _ = self.estimated_position()
            self.hold_target = Setpoint.hold(p, self.estimated_yaw())
        self.events.append((now, f"mode {self.mode_name()}" + (f" ({reason})" if reason else "")))
        self.send_heartbeat(now)

    def set_armed(self, armed: bool, now: float, reason: str = "") -> None:
        if armed == self.armed:
            return
        self.armed = armed
        self.armed_at = now if armed else None
        self.was_airborne = False
        self.landed_since = None
        if armed:
            self.set_home()
            p, _ = self.estimated_position()
            self.hold_target = Setpoint.hold(p, self.estimated_yaw())
        self.events.append((now, ("armed" if armed else "disarmed") + (f" ({reason})" if reason
                                                                        else "")))
        self.send_heartbeat(now)

    # --- the outer loop, every physics step (flight.py) -------------------------------------

    def _control_step(self, t: float) -> None:
        flight.control_step(self, t)


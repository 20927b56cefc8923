"""The rig: a scenario's world, vehicle, clock, scanners and autopilot stub, wired together.

It builds the devices from the scenario, taps every link into the recorder, holds simulated time
after each horizontal scan in lockstep until the navigator answers, samples the truth, watches for
collisions, and at the end hands the judge its evidence. It knows nothing of processes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from emulators.batch import OutputBatch
from emulators.emitter import pace
from emulators.loop import EventLoop, Periodic, SimClock
from emulators.pixhawk.impairment import LinkImpairment
from emulators.pixhawk.stub import PixhawkStub
from emulators.pixhawk.vehicle import AirframeParams, Vehicle
from emulators.pty import PtyPort
from emulators.scip.device import ScipDevice
from harness import kernel
from harness.devices import DeviceGate, GapHolds, ScannerSpec, Unplugs, scan_ranges, scanner_pair
from harness.faults import FaultSchedule, FaultTargets, ScannerTarget
from harness.frames import vpe_to_map
from harness.impair import ImpairedView
from harness.judge import Evidence
from harness.mission import mission_path_map, waypoint_yaws_map
from harness.pilot import Pilot
from harness.quiescence import NavigatorTree
from harness.raycast import ScannerView
from harness.record import ESTIMATE, EVENTS, FAULTS, SETPOINT, TRUTH, Recorder
from harness.safety import crash_depth
from harness.scanmap import ScanMap
from harness.scenario import Scenario
from harness.session import ESTIMATE_ONLY_DONE, End
from harness.trajectory import Trajectory
from harness.world.collision import collision

TRUTH_RATE_HZ = 50.0
# The commands by which a navigator flies (an estimate-only run's navigator must send none).
FLIGHT_COMMANDS = frozenset({mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
                             mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_CMD_NAV_LAND})
CRASH_SINK_MPS = 1.5  # landing on the floor faster than this is a crash, slower a landing
# After the first contact the plant alone runs on this long (motors cut, as after a crash) to
# measure how deep the vehicle's momentum carries it into what it hit.
CRASH_SETTLE_S = 0.3


def _seed(base: int, name: str) -> int:
    """A per-device seed derived from the run's seed, stable across runs and Python versions."""
    return (base * 1000003 + sum((i + 1) * ord(c) for i, c in enumerate(name))) % (2**31)


class Rig:
    def __init__(
        self,
        sc: Scenario,
        *,
        seed: int,
        mode: str,
        speed: float,
        link_dir: Path,
        recorder: Recorder,
        stall_timeout_s: float,
        gcs: str | None = None,
        position_source: str = "vision",
        links: dict[str, str | None] | None = None,  # transports other than ptys (hil run --attach)
    ) -> None:
        self.sc = sc
        self.rec = recorder
        self.frame = sc.map_frame
        self.alpha = math.radians(sc.navigator.alpha_deg)
        self.stall_timeout_s = stall_timeout_s
        self.clock = SimClock()
        self.loop = EventLoop(self.clock, mode=mode, speed=speed, read_only_while_held=True)
        # Lockstep answers SCIP commands at once (a real device waits for the next scan cycle):
        # simulated time stands still while the navigator sets its devices up (see `gate`).
        self.lockstep = mode == "lockstep"
        self.loop.on_stall = lambda hold, now: self.rec.log(now, "harness", f"lockstep stall: {hold.label}")
        self.crash: dict | None = None
        self.truth_rows: list[tuple[float, float, float, float, float]] = []
        self.est_rows: list[tuple[float, float, float, float, float]] = []
        self.est_stamps: list[float] = []  # each estimate's own time (its `usec`), seconds
        self.scan_times: list[float] = []  # when each horizontal scan was taken (simulated)
        self.flight_start: float | None = None
        self._answers = 0
        self._setpoints = 0
        self._scans_owed = 0  # intact horizontal scans written: each owes one estimate
        self._commands = 0  # commands from the navigator that fly: mode, arming, take-off, land
        self._scan_count = 0
        self._map = ScanMap()
        self._closed = False
        self._scan_time: float | None = None

        a = sc.airframe
        params = AirframeParams(
            tilt_tau_s=a.tilt_time_constant_s,
            tilt_max_rad=math.radians(a.tilt_limit_deg),
            yaw_rate_max=math.radians(a.yaw_rate_limit_deg_s),
            drag_per_s=a.drag_per_s,
        )
        start = sc.start
        self.vehicle = Vehicle(
            start=(start.x, start.y, sc.world.floor_m, math.radians(start.yaw_deg)),
            params=params,
            seed=_seed(seed, "vehicle"),
            collision=self._collision,
        )
        self.vehicle.ground_z = sc.world.floor_m
        self.vehicle.on_crash = self._on_crash
        self.vehicle.clearance_world = kernel.clearance_world(sc.world, a.collision_radius_m, a.collision_height_m)
        # Lost, corrupted or late MAVLink on the navigator's link, when faults switch it on.
        self.link_impairment = LinkImpairment(np.random.default_rng(_seed(seed, "link")))
        self.stub = PixhawkStub(
            self.vehicle,
            companion=(links or {}).get("mavlink") or f"serial:{link_dir / 'ttyS1'}",
            companion_filter=self.link_impairment,
            gcs=gcs,
            position_source="truth" if sc.estimate_only else position_source,
            on_companion_message=self._on_nav_message,
            seed=_seed(seed, "stub"),
        )
        # Raw bytes per link: the navigator's serial link, and the ground station's if any.
        for lk in self.stub.links:
            name = "mavlink" if lk.kind == "companion" else lk.kind
            lk.link.tap = lambda d, b, t, name=name: self.rec.raw(name, d, t, b)
        self.stub.attach(self.loop)
        # Estimate-only: the harness flies the mission on the true state; the navigator localizes.
        self.estimate_only = sc.estimate_only
        self.pilot = Pilot(sc, self.stub) if sc.estimate_only else None
        self.mavlink_path = self.stub.links[0].link.path

        # What the scanners see, through the impairments faults may switch on.
        v = self.vehicle
        self.view_h = ImpairedView(ScannerView(sc.world, a.lidar_h, v.pose_at, pose_rows=v.recent_rows),
                                   np.random.default_rng(_seed(seed, "view_h")))
        self.view_v = ImpairedView(ScannerView(sc.world, a.lidar_v, v.pose_at, pose_rows=v.recent_rows),
                                   np.random.default_rng(_seed(seed, "view_v")))
        self.lidar_h, self.lidar_v = scanner_pair(
            self.loop, self.clock, link_dir,
            ScannerSpec(sc.devices.lidar_h.model, self.view_h, self._on_scan_h, _seed(seed, "lidar_h"),
                        sc.devices.lidar_h.timer_start_ms),
            ScannerSpec(sc.devices.lidar_v.model, self.view_v, self._on_scan_v, _seed(seed, "lidar_v"),
                        sc.devices.lidar_v.timer_start_ms),
            instant=self.lockstep, links=links)
        self.lidar_h.port.tap = lambda d, b, t: self.rec.raw("lidar_h", d, t, b)
        self.lidar_v.port.tap = lambda d, b, t: self.rec.raw("lidar_v", d, t, b)
        # Each iteration's output to a pty goes out in one write per port, in order, the
        # horizontal scanner's last (docs/CONTRACT.md, "Lockstep").
        self._out_batch = OutputBatch(last=self.lidar_h.port)
        ptys = [p for p in (self.lidar_h.port, self.lidar_v.port, getattr(self.stub.links[0].link, "port", None))
                if isinstance(p, PtyPort)]
        for port in ptys:
            port.batch = self._out_batch
        self.loop.add_flush(self._out_batch.flush)
        # Realtime: each port's output leaves at its own time from the emitter's thread, the
        # loop running ahead to have it ready (emulators/emitter.py). Lockstep has no wall time;
        # other transports (TCP, UDP, a serial device) write as the loop gets to them, so with
        # any of them there is no lead, or their bytes would leave early.
        ports = [self.lidar_h.port, self.lidar_v.port,
                 *(getattr(lk.link, "port", None) for lk in self.stub.links)]
        self.paced_ports = [p for p in ports if isinstance(p, PtyPort)]
        self._pace = not self.lockstep and len(self.paced_ports) == len(ports)
        # While the horizontal scanner is silent, time holds after each write until the
        # navigator has settled (added after the batch: its flush has written by then).
        self._gaps = GapHolds(self.loop, self.lidar_h, ptys, stall_timeout_s,
                              lambda t, text: self.rec.log(t, "harness", text), lambda: self._gate.ready())
        self._unplugs = Unplugs(self.loop, ptys, stall_timeout_s)
        self.lidar_h_path, self.lidar_v_path = str(self.lidar_h.port.path), str(self.lidar_v.port.path)
        targets = FaultTargets(
            scanners={"lidar_h": ScannerTarget(self.lidar_h.faults, self.view_h),
                      "lidar_v": ScannerTarget(self.lidar_v.faults, self.view_v)},
            world=sc.world, link=self.link_impairment, autopilot=self.stub, vehicle=self.vehicle)
        self._gate = DeviceGate(self.loop, self.lidar_h, self.lidar_v, self.stub, stall_timeout_s * 4)
        self.faults = FaultSchedule(sc.faults, targets, lambda t, e: self.rec.json(FAULTS, t, e),
                                    str(sc.path))
        self.loop.add(self.faults)
        sampler = Periodic(1.0 / TRUTH_RATE_HZ, self._sample)
        self.loop.add(sampler)
        # The plant's steps, the autopilot's streams and the truth samples between two scanner
        # (or fault) events run in one iteration while the session would see nothing to act on
        # (see `_unobserved`); their bytes go out together before the next scan. The scanners
        # and the fault schedule are steady: they act on their own events and bytes read.
        self._mission_done_seen = False
        self.loop.batch_while_alone((self.vehicle, self.stub, sampler), self._unobserved,
                                    steady=(self.lidar_h, self.lidar_v, self.faults),
                                    ahead=self.stub.ahead.plan, runner=self.vehicle,
                                    horizon=self._unobserved_until)
        self.rec.floor_plan(0.0, sc.world.plan_boxes())
        self.emitter = pace(self.loop, self.paced_ports) if self._pace else None  # last: a thread

    # --- hooks ---------------------------------------------------------------------------------

    def _collision(self, pos: np.ndarray) -> str | None:
        a = self.sc.airframe
        hit = collision(self.sc.world, pos, a.collision_radius_m, a.collision_height_m)
        if hit is None:
            return None
        if hit.kind == "floor" and self.vehicle.state.vel[2] > -CRASH_SINK_MPS:
            return None  # a landing, not a crash
        return str(hit)

    def _on_crash(self, what: str, t: float) -> None:
        if self.crash is None:
            st = self.vehicle.state
            p = st.pos
            self.crash = {"t": t, "what": what, "x": float(p[0]), "y": float(p[1]), "z": float(p[2]),
                          "speed_mps": float(np.linalg.norm(st.vel))}
            self.rec.json(EVENTS, t, {"event": "crash", **self.crash})

    def _on_nav_message(self, msg: mavlink.MAVLink_message, now: float) -> None:
        kind = msg.get_type()
        if kind == "VISION_POSITION_ESTIMATE":
            x, y, z, yaw = vpe_to_map(msg.x, msg.y, msg.z, msg.yaw)
            # Stamped with the time of the scan it answers (the latest one written); one that
            # answers no scan (dead reckoning while the scanner is silent) with its arrival.
            owed = self._answers < self._scans_owed and self._scan_time is not None
            self.est_rows.append((self._scan_time if owed else now, x, y, z, yaw))
            self.est_stamps.append(msg.usec / 1e6)
            self._answers += 1
            w = self.frame.map_to_world(np.array([x, y, z]))
            self.rec.pose(ESTIMATE, self.est_rows[-1][0], "world", tuple(w), (0.0, 0.0, float(self.frame.yaw_map_to_world(yaw))))
            self._map.estimate(x, y, yaw)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self._setpoints += 1
            self.rec.json(SETPOINT, now, {
                "type_mask": msg.type_mask, "frame": msg.coordinate_frame,
                "x": msg.x, "y": msg.y, "z": msg.z, "vx": msg.vx, "vy": msg.vy, "vz": msg.vz,
                "afx": msg.afx, "afy": msg.afy, "afz": msg.afz, "yaw": msg.yaw, "yaw_rate": msg.yaw_rate,
            })
        elif kind == "STATUSTEXT":
            self.rec.log(now, "navigator", msg.text)
        elif kind in ("COMMAND_LONG", "COMMAND_INT") and msg.command in FLIGHT_COMMANDS:
            self._commands += 1

    def _on_scan_h(self, dev: ScipDevice, now: float) -> None:
        self._scan_count += 1
        # An estimate is judged against the pose when its scan was taken: the moment the sweep
        # passed the scanner's front (the sweep ended `now`). Truth is taken there exactly, not
        # interpolated across a shove or a yaw step between two samples.
        m = dev.model
        self._scan_time = now - m.period_s + m.period_s * m.afrt / m.ares
        self.scan_times.append(self._scan_time)
        p = self.vehicle.pose_at(np.array([self._scan_time]))[0].tolist()
        self._truth_at(self._scan_time, p)
        self.rec.pose(TRUTH, self._scan_time, "world", p[:3], p[3:])
        got = scan_ranges(dev)
        if got is not None:
            r, ang = got
            self.rec.laser_scan("/lidar_h/scan", now, "lidar_h", float(ang[0]), float(ang[-1]),
                                np.where(np.isfinite(r), r, 0.0))
            self._map.scan(self._scan_count, r, ang)
        if not dev.last_scan_intact:
            return  # corrupted or torn on purpose: a correct navigator drops it, nothing to wait for
        self._scans_owed = max(self._scans_owed, self._answers) + 1
        self._gaps.scan_held(now)
        n0, s0 = self._answers, self._setpoints
        # Lockstep: simulated time stands still until the navigator answers this scan with its
        # estimate, and with a setpoint too once it has started sending them; and, if it opened
        # a device again before answering (a scanner back after an unplug), until that device
        # runs, so its whole handshake is taken in at this instant, however the navigator's
        # commands interleave with its answer on this machine.
        self.loop.hold(
            lambda: (self._answers > n0 and (self._setpoints == 0 or self._setpoints > s0)
                     and self._gate.ready()),
            self.stall_timeout_s,
            f"scan {self._scan_count} at t={now:.3f}s",
        )

    def _on_scan_v(self, dev: ScipDevice, now: float) -> None:
        got = scan_ranges(dev)
        if got is not None:
            r, ang = got
            self.rec.laser_scan("/lidar_v/scan", now, "lidar_v", float(ang[0]), float(ang[-1]),
                                np.where(np.isfinite(r), r, 0.0))

    def _truth_at(self, t: float, p: list[float]) -> None:  # p: world x, y, z, roll, pitch, yaw
        self.truth_rows.append((t, *self.frame.pose_world_to_map(p[0], p[1], p[2], p[5])))

    def _sample(self, now: float) -> None:
        s = self.vehicle.state
        xyz, rpy = s.pos.tolist(), [s.roll, s.pitch, s.yaw]
        self._truth_at(now, xyz + rpy)
        if self.flight_start is None and xyz[2] - self.sc.world.floor_m > 0.3:
            self.flight_start = now
        self.rec.pose(TRUTH, now, "world", xyz, rpy)
        self.rec.transform(now, "world", "base_link", xyz, rpy)

    # --- what the run loop asks --------------------------------------------------------------------

    def gate(self) -> None:
        self._gate.hold_until_ready()

    def settle_with(self, tree: NavigatorTree | None, why_not: str = "") -> None:
        self._gaps.watch(tree, why_not)
        self._unplugs.watch(tree)

    def answers(self) -> int:
        return self._answers

    def link_values(self) -> dict[str, str]:
        """The template values of the devices' links (docs/CONTRACT.md)."""
        return {"lidar_h": self.lidar_h_path, "lidar_v": self.lidar_v_path,
                "mavlink": f"serial:{self.mavlink_path}:921600" if self.mavlink_path.startswith("/")
                else self.mavlink_path}

    def ended(self, now: float) -> End | None:
        if self.crash is not None:
            return End.crash(self.crash["what"], self.crash["t"])
        if now >= self.sc.time_limit_s:
            return End.time_limit(self.sc.time_limit_s)
        if self.pilot is not None and self.pilot.done:
            return ESTIMATE_ONLY_DONE
        return None

    def _unobserved(self) -> bool:
        """Whether the session, between two iterations, would do nothing now: the run has not
        ended, the mission is not done (nor ever was: the exit grace counts from then) and the
        devices need no hold, nor the scanner is silent (each autopilot message then its own
        iteration, for the gap holds). Only then may the loop run the plant's next step at once."""
        if self._mission_done_seen:
            return False
        if self.mission_done():
            self._mission_done_seen = True
            return False
        now = self.clock.now
        return self.ended(now) is None and self._gate.ready() and not self._gaps.silent(now)

    def _unobserved_until(self) -> float:
        """A simulated time before which `_unobserved()`, true now, stays true while only the
        plant's planned steps run (no crash, no landing, no byte read): the time limit, the
        scanner falling silent, a scanner's stall ending."""
        return min(self.sc.time_limit_s, self._gaps.silent_from(), self._gate.ready_until())

    def navigator_connected(self) -> bool:
        return self._gate.navigator_connected()

    def mission_done(self) -> bool:
        if self.pilot is not None:
            return self.pilot.done
        # Flew (the truth left the ground), then landed and disarmed.
        return self.flight_start is not None and not self.stub.armed and self.vehicle.state.landed

    def progress(self) -> str:
        err = ""
        if self.est_rows and self.truth_rows:
            e, t = self.est_rows[-1], self.truth_rows[-1]
            err = f"  position error {math.hypot(e[1] - t[1], e[2] - t[2]):.2f} m"
        return f"{self.stub.mode_name():<14} {'armed' if self.stub.armed else 'disarmed'}{err}   "

    def scan_points(self) -> np.ndarray:
        return self._map.points()

    def evidence(self) -> Evidence:
        dropped = {"lidar_h": self.lidar_h.port.dropped_bytes, "lidar_v": self.lidar_v.port.dropped_bytes}
        ev = Evidence(
            truth=Trajectory.from_rows(sorted(dict((r[0], r) for r in self.truth_rows).values())),
            estimate=Trajectory.from_rows(self.est_rows),
            mission_path=mission_path_map(self.sc),
            waypoint_yaw=waypoint_yaws_map(self.sc),
            estimate_stamps=np.array(self.est_stamps),
            scan_times=np.array(self.scan_times),
            fault_at_s=min((float(f["at_s"]) for f in self.sc.faults), default=None),
            setpoints=self._setpoints,
            commands=self._commands,
            alpha_rad=self.alpha,
            flight_start=self.flight_start,
            landed=bool(self.vehicle.state.landed and self.flight_start is not None),
            disarmed=not self.stub.armed,
            collisions=[self.crash] if self.crash else [],
            stalls=self.loop.stats.stalls,
            bytes_dropped=dropped,
            frames_dropped=self.lidar_h.scans_dropped + self.lidar_v.scans_dropped,
            bad_frames=self.stub.counters.bad_frames,
            sim_time_s=self.clock.now,
            estimate_only=self.estimate_only,
        )
        if self.crash is not None:  # last: the plant steps on from here to measure the depth
            a = self.sc.airframe
            self.crash["deepest"] = crash_depth(self.vehicle, lambda p: collision(
                self.sc.world, p, a.collision_radius_m, a.collision_height_m), CRASH_SETTLE_S)
        return ev

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for dev in (self.lidar_h, self.lidar_v):
            dev.close()
        self.stub.close()
        if self.emitter is not None:
            self.emitter.stop()
        self.loop.close()

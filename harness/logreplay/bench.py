"""The devices of one log replay on one lockstep loop: the replayed horizontal scanner, a
URG-04LX that sees a flat floor at a fixed height (the navigator needs a vertical scanner too),
and a passive Pixhawk stub (position source "vision", on the ground, never armed) that takes the
estimates and reports the log's attitude and yaw rate (`motion`), or says it has no gyro when the
log has neither IMU nor odometry or they are withheld (docs/CONTRACT.md, "An autopilot without a
gyro"). Time holds after each scan until the navigator's VISION_POSITION_ESTIMATE, so every
recorded scan is answered once, whatever this machine's speed. Every link's bytes, the scans and
the estimates go to the recorder.

The replayed scanner turns at the recorded sensor's speed (its sweep) and sends one revolution
per recorded scan at the log's rate (harness/logreplay/scanner.py): scan k about k scan periods
after the first, to a revolution. An estimate is stamped with the recorded time
of the scan it answers moved to the moment the sweep passed the scanner's front (the log stamps
the first beam or the end of the revolution, the navigator estimates the pose at the front).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from emulators.loop import EventLoop, SimClock
from emulators.pixhawk.stub import PixhawkStub
from emulators.pixhawk.vehicle import Vehicle, VehicleState
from harness.devices import LINK_FILES, DeviceGate, ScannerSpec, scanner_pair
from harness.frames import MOUNT_V, vpe_to_map
from harness.logreplay.motion import LogMotion
from harness.logreplay.scanner import LogSource, ScanSchedule, scanner_model
from harness.logs import LaserLog
from harness.raycast import ScannerView
from harness.record import ESTIMATE, Recorder
from harness.session import END_OF_LOG, End
from harness.trajectory import Trajectory
from harness.world.model import World

STALL_TIMEOUT_S = 5.0
# The vertical scanner sees a flat floor this far below it (a vehicle hovering at about 1 m).
FLOOR_HEIGHT_M = 1.0
# No ceiling within the URG-04LX's reach: the floor is all it sees.
FLOOR_WORLD = World(name="flat floor", floor_m=0.0, ceiling_m=1000.0)


class LogBench:
    """A bench (harness.session.Bench) replaying `log`; the navigator is started by the session."""

    def __init__(self, log: LaserLog, link_dir: Path, stall_timeout_s: float = STALL_TIMEOUT_S,
                 recorder: Recorder | None = None, sensors: bool = True) -> None:
        self.log = log
        self.rec = recorder
        self.stall_timeout_s = stall_timeout_s
        self.clock = SimClock()
        self.loop = EventLoop(self.clock, mode="lockstep", read_only_while_held=True)
        self.model = scanner_model(log)
        self.schedule = ScanSchedule(log)
        self.source = LogSource(log)
        self.est_rows: dict[int, tuple[float, float, float, float, float]] = {}
        self._scan_k: int | None = None
        self._answers = 0
        self.motion = LogMotion(log, self.schedule.times()) if sensors else None
        self.has_gyro = self.motion is not None and self.motion.has_gyro
        self.vehicle = Vehicle(start=(0.0, 0.0, 0.0, 0.0))
        self.vehicle.on_step = self._on_step
        self.stub = PixhawkStub(self.vehicle, companion=f"serial:{link_dir / LINK_FILES['mavlink']}",
                                position_source="vision", on_companion_message=self._on_nav_message,
                                has_gyro=self.has_gyro)
        if self.rec is not None:
            rec = self.rec
            self.stub.links[0].link.tap = lambda d, b, t: rec.raw("mavlink", d, t, b)
        self.stub.attach(self.loop)
        floor = ScannerView.fixed(FLOOR_WORLD, MOUNT_V, (0.0, 0.0, FLOOR_HEIGHT_M, 0.0, 0.0, 0.0))
        self.lidar_h, self.lidar_v = scanner_pair(
            self.loop, self.clock, link_dir, ScannerSpec(self.model, self.source, self._on_scan,
                                                 revolutions=self.schedule.revolutions),
            ScannerSpec("URG-04LX", floor), instant=True)
        if self.rec is not None:
            rec = self.rec
            self.lidar_h.port.tap = lambda d, b, t: rec.raw("lidar_h", d, t, b)
            self.lidar_v.port.tap = lambda d, b, t: rec.raw("lidar_v", d, t, b)
        self.scan_sim_t: dict[int, float] = {}  # scan index -> simulated time it was written
        self.mavlink_path = self.stub.links[0].link.path
        self._gate = DeviceGate(self.loop, self.lidar_h, self.lidar_v, self.stub, stall_timeout_s * 4)
        m, sweep = self.model, self.model.period_s  # one revolution: the sweep, not the log's period
        front = m.afrt / m.ares * sweep  # after the sweep's step 0
        self.front_delay_s = (front - m.amin / m.ares * sweep if log.stamp == "first"
                              else front - sweep)

    def link_values(self) -> dict[str, str]:
        return {"lidar_h": str(self.lidar_h.port.path), "lidar_v": str(self.lidar_v.port.path),
                "mavlink": f"serial:{self.mavlink_path}:921600"}

    # --- the bench protocol ----------------------------------------------------------------------

    def answers(self) -> int:
        """Estimates received so far (every VISION_POSITION_ESTIMATE counts)."""
        return self._answers

    def gate(self) -> None:
        """While the navigator sets up its devices simulated time waits, so no recorded scan is
        measured before it listens."""
        self._gate.hold_until_ready()

    def settle_with(self, tree: object, why_not: str = "") -> None:
        """A log's scans come as they were recorded: its silences are no faults to ride through,
        so no holds are taken for them."""

    def navigator_connected(self) -> bool:
        return self._gate.navigator_connected()

    def mission_done(self) -> bool:
        return False  # a replay ends with its log, not with a mission

    def ended(self, now: float) -> End | None:
        return END_OF_LOG if self.source.exhausted and not self.loop.holding else None

    def progress(self) -> str:
        return f"scan {self.source.served}/{len(self.log)}"

    def close(self) -> None:
        for dev in (self.lidar_h, self.lidar_v):
            dev.close()
        self.stub.close()
        self.loop.close()

    # --- hooks ---------------------------------------------------------------------------------

    def _on_scan(self, dev: object, now: float) -> None:
        k = self.source.served - 1  # the revolution just written
        if k >= len(self.log):
            return  # past the end: nothing recorded to answer
        self._scan_k = k
        self.scan_sim_t[k] = now
        if self.rec is not None:
            s = self.log.scans[k]
            r = s.valid_ranges()
            self.rec.laser_scan("/lidar_h/scan", now, "lidar_h", s.angle_min, s.angle_max,
                                np.where(np.isfinite(r), r, 0.0).tolist())
        n0 = self._answers
        self.loop.hold(lambda: self._answers > n0, self.stall_timeout_s, f"scan {k}")

    def _on_nav_message(self, msg: mavlink.MAVLink_message, now: float) -> None:
        if msg.get_type() != "VISION_POSITION_ESTIMATE" or self._scan_k is None:
            return
        self._answers += 1
        k = self._scan_k
        if k not in self.est_rows:
            # Stamped with the recorded time of the scan it answers.
            t = self.log.scans[k].t + self.front_delay_s
            self.est_rows[k] = (t, *vpe_to_map(msg.x, msg.y, msg.z, msg.yaw))
            if self.rec is not None:
                _, x, y, z, yaw = self.est_rows[k]
                self.rec.pose(ESTIMATE, now, "map", (x, y, z), (0.0, 0.0, yaw))

    def _on_step(self, state: VehicleState) -> None:
        # The gyro and attitude of the revolution now being measured (harness/pilot.py sets the
        # reported rates the same way). Without a gyro source the stub itself says "no gyro"
        # (has_gyro=False): the plant's zeros are never reported as a measurement.
        j = self.source.served
        if self.motion is None or not self.has_gyro:
            return
        state.roll, state.pitch = self.motion.attitude(j)
        state.rates = np.array([0.0, 0.0, self.motion.yaw_rate(j)])

    def estimate(self) -> Trajectory:
        return Trajectory.from_rows([self.est_rows[k] for k in sorted(self.est_rows)])

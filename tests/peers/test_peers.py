"""The peer navigators localize against the emulators in lockstep, without the harness run loop.

Each test builds the devices itself: a lockstep EventLoop, an emulated UTM-30LX whose ranges are
ray-cast in a small room written here, and the Pixhawk stub on a serial pty. The vehicle is moved
kinematically along a known path (3.5 m with a 30 degree turn); after every scan time stands still
until the peer has answered with a VISION_POSITION_ESTIMATE, as the harness does. The peer's last
estimate (NED-style, map frame) must match the truth converted into the contract's map frame.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from emulators.loop import EventLoop
from emulators.pixhawk.stub import PixhawkStub
from emulators.pixhawk.vehicle import Vehicle
from emulators.scip.device import ScipDevice
from harness.frames import MOUNT_H, MOUNT_V, MapFrame
from harness.raycast import ScannerView
from harness.world.floorplan import load_world

pytestmark = pytest.mark.e2e

ROOT = Path(__file__).resolve().parents[2]
PEERS = ("kiss_icp_nav", "gicp_nav")
MATCHER_MODULE = {"kiss_icp_nav": "kiss_icp", "gicp_nav": "small_gicp"}

ROOM = """
name = "peer_room"
ceiling_m = 2.5

[[wall]]
name = "outer"
points = [[0, 0], [8, 0], [8, 6], [0, 6]]
closed = true

[[box]]
name = "crate"
center = [5.5, 4.2]
size = [1.0, 0.6]
bottom_m = 0.0
top_m = 1.0

[[box]]
name = "cabinet"
center = [2.0, 1.2]
size = [0.8, 0.5]
yaw_deg = 30.0
bottom_m = 0.0
top_m = 1.8
"""

START = (1.5, 3.0, math.radians(12.0))  # x, y (m), yaw (rad), world ENU
STILL_S = 0.5  # held still this long after the first scan, then the path
MOVE_S = 7.0  # 3.5 m at 0.5 m/s, turning 30 degrees
TURN = math.radians(30.0)
ALPHA_DEG = 90.0
# Bounds from the brief: a scan matcher must follow a 3-4 m path to these.
MAX_POS_ERR_M = 0.15
MAX_YAW_ERR_DEG = 3.0
MAX_HEIGHT_ERR_M = 0.05  # the median of the beams near straight down, 30 mm noise
HOLD_TIMEOUT_S = 20.0  # wall time one scan may wait for its answer before the test gives up


def path(s: float) -> tuple[float, float, float]:
    """The vehicle's world pose `s` seconds into the motion (clamped at both ends)."""
    s = min(max(s, 0.0), MOVE_S)
    x0, y0, yaw0 = START
    return x0 + 0.5 * s, y0 + 0.1 * math.sin(s), yaw0 + TURN * s / MOVE_S


class Drive:
    """The devices, the path and the counters of one peer run."""

    def __init__(self, tmp: Path, faults: dict[int, str] | None = None,
                 height: float = 0.0) -> None:
        (tmp / "room.toml").write_text(ROOM)
        world = load_world(tmp / "room.toml")
        self.loop = EventLoop(mode="lockstep")
        self.vehicle = Vehicle(start=(START[0], START[1], 0.0, START[2]))
        self.vpes: list[tuple[float, object]] = []
        self.stub = PixhawkStub(self.vehicle, companion="serial:" + str(tmp / "ttyS1"),
                                position_source="truth", on_companion_message=self._on_message)
        self.stub.attach(self.loop)
        self.vehicle.pre_step = self._kinematic  # after attach: the stub sets its own there
        self.t_first: float | None = None
        view = ScannerView(world, MOUNT_H, self.vehicle.pose_at)
        self.device = ScipDevice("UTM-30LX", self.loop.clock, link=tmp / "ttyACM0", source=view,
                                 instant=True, on_scan_written=self._on_scan)
        self.loop.add(self.device)
        self.height = height  # > 0: fly at this height and give the peer the vertical scanner
        self.vertical: ScipDevice | None = None
        if height > 0:
            view_v = ScannerView(world, MOUNT_V, self.vehicle.pose_at)
            self.vertical = ScipDevice("URG-04LX", self.loop.clock, link=tmp / "ttyACM1",
                                       source=view_v, instant=True, seed=1)
            self.loop.add(self.vertical)
        self.scans = 0
        self.heartbeats = 0
        # scan number -> fault applied to the scan after it (corrupt_next, tear_next, garbage)
        self.faults = faults or {}
        self.unanswerable: set[int] = set()  # scans the peer must drop
        self.lidar = tmp / "ttyACM0"
        self.mavlink = "serial:" + str(tmp / "ttyS1") + ":921600"

    def _on_message(self, m: object, now: float) -> None:
        if m.get_type() == "VISION_POSITION_ESTIMATE":
            self.vpes.append((now, m))
        elif m.get_type() == "HEARTBEAT":
            self.heartbeats += 1

    def _kinematic(self, t: float) -> None:
        # Pose for the end of this physics step; step() keeps a landed vehicle where it is put.
        s = -math.inf if self.t_first is None else t + self.vehicle.p.dt - self.t_first - STILL_S
        x, y, yaw = path(s)
        st = self.vehicle.state
        st.pos = np.array([x, y, self.height])
        st.vel = np.zeros(3)  # no fall between steps when flying
        st.yaw = yaw

    def _on_scan(self, device: ScipDevice, now: float) -> None:
        if self.t_first is None:
            self.t_first = now
        self.scans += 1
        fault = self.faults.get(self.scans)
        if fault == "garbage":
            device.faults.insert_garbage(b"\x00\xffjunk\n#MD0\n" * 3)
        elif fault is not None:
            getattr(device.faults, fault)(1)  # runs at once, before the next scan goes out
            self.unanswerable.add(self.scans + 1)
        if self.scans in self.unanswerable:
            return  # a bad scan gets no answer: no hold
        n0 = len(self.vpes)
        self.loop.hold(lambda: len(self.vpes) > n0, HOLD_TIMEOUT_S, label="scan")

    def run(self, peer: str, tmp: Path, stop_signal: int = signal.SIGTERM, rate: float = 40.0
            ) -> tuple[subprocess.CompletedProcess, MapFrame]:
        self.rate = rate
        cmd = [sys.executable, "-m", f"examples.peers.{peer}", "--lidar-h", str(self.lidar),
               "--mavlink", self.mavlink, "--alpha", str(ALPHA_DEG),
               "--trajectory-out", str(tmp / f"{peer}.tum"), "--rate", str(rate)]
        if self.vertical is not None:
            cmd += ["--lidar-v", str(tmp / "ttyACM1")]
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                env={**os.environ, "PYTHONPATH": str(ROOT)})
        link = self.stub.links[0].link
        # Time stands still while the peer sets its devices up, as in the harness.
        self.loop.hold(lambda: self.device.streaming and link.port.connected and (
            self.vertical is None or self.vertical.streaming), 30.0, "setup")
        total = int((STILL_S + MOVE_S + 0.5) * rate)
        try:
            self.loop.run(stop=lambda: self.scans >= total or proc.poll() is not None
                          or self.loop.stats.stalls > 0)
            # Let the last hold release (the peer's answer to the last scan).
            self.loop.run(stop=lambda: not self.loop.holding or proc.poll() is not None
                          or self.loop.stats.stalls > 0)
        finally:
            if proc.poll() is None:
                proc.send_signal(stop_signal)
            try:
                out, err = proc.communicate(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()  # it ignored the signal: do not leave it behind
                out, err = proc.communicate()
            self.device.close()
            if self.vertical is not None:
                self.vertical.close()
            self.stub.close()
            self.loop.close()
        x0, y0, yaw0 = START
        frame = MapFrame.from_start(x0, y0, 0.0, yaw0, ALPHA_DEG)
        return subprocess.CompletedProcess(cmd, proc.returncode, out, err), frame


def check_estimates(drive: Drive, done: subprocess.CompletedProcess, frame: MapFrame,
                    peer: str) -> str:
    """The checks every run must pass; returns the peer's summary line."""
    err = done.stderr.decode(errors="replace")
    assert done.returncode == 0, err
    assert drive.loop.stats.stalls == 0, err
    assert drive.scans >= int((STILL_S + MOVE_S) * drive.rate)
    # One estimate per good scan (the peer answered every hold), none for a bad one.
    answered = drive.scans - len(drive.unanswerable)
    assert answered - 1 <= len(drive.vpes) <= answered, (len(drive.vpes), answered)
    summary = err.strip().splitlines()[-1]
    assert summary.startswith(f"{peer}: ") and "matcher median" in summary, err
    assert summary.endswith(f"dropped {len(drive.unanswerable)}"), summary
    # HEARTBEAT at 1 Hz of scan time.
    sim_s = drive.scans / drive.rate
    assert abs(drive.heartbeats - sim_s) <= 1.5, (drive.heartbeats, sim_s)

    t_last, last = drive.vpes[-1]
    truth = drive.vehicle.pose_at(np.array([t_last]))[0]
    want = frame.world_to_map(truth[:3])
    want_yaw = frame.yaw_world_to_map(truth[5])
    got = np.array([last.x, -last.y])  # NED-style -> map frame (CONTRACT.md)
    pos_err = float(np.hypot(*(got - want[:2])))
    yaw_err = math.degrees(abs(math.remainder(-last.yaw - want_yaw, 2 * math.pi)))
    print(f"{peer}: final error {pos_err * 100:.1f} cm, {yaw_err:.2f} deg; {summary}")
    assert pos_err < MAX_POS_ERR_M, (pos_err, got, want, err)
    assert yaw_err < MAX_YAW_ERR_DEG, (yaw_err, err)
    assert abs(-last.z - drive.height) < MAX_HEIGHT_ERR_M, (last.z, drive.height)
    # The first estimate is the origin, heading along the grid direction nearest the start yaw.
    first = drive.vpes[0][1]
    assert abs(first.x) < 0.02 and abs(first.y) < 0.02
    assert math.degrees(abs(-first.yaw - frame.yaw_world_to_map(START[2]))) < MAX_YAW_ERR_DEG
    # usec comes from the scan timestamps: 25 ms apart at 40 Hz (50 ms across a dropped scan).
    steps = np.diff([m.usec for _, m in drive.vpes])
    assert np.all(steps > 0) and abs(np.median(steps) - 1e6 / drive.rate) <= 1000
    return summary


@pytest.mark.parametrize("peer", PEERS)
def test_peer_follows_the_path(peer, tmp_path):
    pytest.importorskip(MATCHER_MODULE[peer])
    drive = Drive(tmp_path)
    done, frame = drive.run(peer, tmp_path)
    check_estimates(drive, done, frame, peer)
    lines = (tmp_path / f"{peer}.tum").read_text().splitlines()
    assert len(lines) == len(drive.vpes)


@pytest.mark.parametrize("peer", PEERS)
def test_peer_drops_bad_scans_and_resynchronises(peer, tmp_path):
    pytest.importorskip(MATCHER_MODULE[peer])
    # A wrong sum, a scan cut mid-line that runs into the next echo, and line noise between
    # scans; stopped with SIGINT this time.
    drive = Drive(tmp_path, faults={40: "corrupt_next", 80: "tear_next", 120: "garbage",
                                    160: "tear_next"})
    done, frame = drive.run(peer, tmp_path, stop_signal=signal.SIGINT)
    check_estimates(drive, done, frame, peer)
    assert len(drive.unanswerable) == 3


def test_peer_at_10_hz_with_height_from_the_vertical_scanner(tmp_path):
    # --rate 10 makes MD skip 3; --lidar-v adds the URG-04LX (SCIP 1.1 at power-on) for z.
    pytest.importorskip("small_gicp")
    drive = Drive(tmp_path, height=0.8)
    done, frame = drive.run("gicp_nav", tmp_path, rate=10.0)
    check_estimates(drive, done, frame, "gicp_nav")
    assert drive.vertical is not None and drive.vertical.scip_version == "2.0"


@pytest.mark.parametrize("peer", PEERS)
def test_peer_is_deterministic(peer, tmp_path):
    pytest.importorskip(MATCHER_MODULE[peer])
    runs = []
    for k in range(2):
        out = tmp_path / str(k)
        out.mkdir()
        drive = Drive(out)
        done, _ = drive.run(peer, out)
        assert done.returncode == 0, done.stderr
        runs.append([(m.usec, m.x, m.y, m.yaw) for _, m in drive.vpes])
    assert runs[0] == runs[1]


BAD_ARGS = {
    "negative alpha": ["--lidar-h", "/dev/null", "--mavlink", "serial:/dev/null:921600",
                       "--alpha", "-5"],
    "udp link": ["--lidar-h", "/dev/null", "--mavlink", "udp:127.0.0.1:14540"],
    "no scanner": ["--mavlink", "serial:/dev/null:921600"],
    "unknown option": ["--lidar-h", "/dev/null", "--mavlink", "serial:/dev/null", "--fly"],
}


@pytest.mark.parametrize("peer", PEERS)
@pytest.mark.parametrize("case", sorted(BAD_ARGS))
def test_bad_argument_exits_2(peer, case):
    pytest.importorskip(MATCHER_MODULE[peer])
    done = subprocess.run([sys.executable, "-m", f"examples.peers.{peer}", *BAD_ARGS[case]],
                          cwd=ROOT, capture_output=True, timeout=60,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 2, done.stderr
    err = done.stderr.decode().strip().splitlines()
    assert len(err) == 1 and "error" in err[0], err

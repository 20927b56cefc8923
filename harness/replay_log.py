"""`hil replay-log`: feed a recording of real scans through an emulated scanner into a navigator
in localize-only mode and score its estimate against the recording's reference poses.

The horizontal scanner is a `ScipDevice` with a custom model built from the log's geometry (its
PP table says ARES, AMIN/AMAX/AFRT, DMIN/DMAX and SCAN as the recording's device would), and its
range source hands out the recorded ranges of scan k for the k-th revolution it measures, with
no added noise. The navigator needs a vertical scanner too (orthonav requires --lidar-v): a
URG-04LX that sees a flat floor at a fixed height. The Pixhawk stub is passive: position source
"vision", the vehicle on the ground, never armed; it takes the estimates and streams attitude
zeros. Time runs in lockstep and holds after each scan until the navigator's
VISION_POSITION_ESTIMATE, so every recorded scan is answered once, whatever this machine's speed.

Score: the estimate (VPE back in the map frame: x, -y, -z, -yaw), stamped with the recorded time
of the scan it answers moved to the moment the sweep passed the scanner's front (the log stamps
the first beam, the navigator estimates the pose at the front), against the reference poses interpolated at those times, planar (the
references have no height), after evo's origin alignment of SE(3) poses (the log's frame and the
navigator's map frame differ by a rigid transform: position and heading of the first pose).
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from emulators.loop import EventLoop, SimClock
from emulators.pixhawk.stub import PixhawkStub
from emulators.pixhawk.vehicle import Vehicle
from emulators.scip.device import ScipDevice
from emulators.scip.models import UTM_30LX, RangeNoise, ScannerModel
from harness import metrics
from harness.frames import MOUNT_V
from harness.logs import LaserLog, LogError, read_log
from harness.process import NavigatorError, NavProcess, expand
from harness.raycast import ScannerView
from harness.trajectory import Trajectory
from harness.world.model import World

REPO = Path(__file__).resolve().parent.parent
DEFAULT_MAX_ATE_M = 0.5
DEFAULT_ALPHA_DEG = 90.0
# The vertical scanner sees a flat floor this far below it (a vehicle hovering at about 1 m).
FLOOR_HEIGHT_M = 1.0
# No ceiling within the URG-04LX's reach: the floor is all it sees.
FLOOR_WORLD = World(name="flat floor", floor_m=0.0, ceiling_m=1000.0)
STALL_TIMEOUT_S = 5.0
MAX_CONSECUTIVE_STALLS = 3
OPEN_TIMEOUT_S = 20.0
# Wall seconds the start waits for a navigator to open the vertical scanner (as the rig does).
VERTICAL_GRACE_S = 3.0
# The recorded beams may sit this far (a fraction of one step) from the emulated steps, at
# the far end of the sweep, before the geometry counts as one a SCIP device cannot express.
MAX_STEP_SLIP = 0.25
# A SCIP distance is 3 characters of 6 bits (SCIP_NOTES 1.3): mm up to 2**18 - 1.
SCIP_MAX_MM = 262143
# Error codes (1..19) lie below DMIN, so DMIN must stay above them whatever the log says.
MIN_DMIN_MM = 20
MISSION_TOML = """# replay-log: localize only; the navigator never flies this
takeoff_height_m = 1.0
climb_speed_mps = 0.5
land_speed_mps = 0.3

[[waypoint]]
x = 0.0
y = 0.0
z = 1.0
yaw_deg = 0.0
speed_mps = 0.5
hold_s = 1.0
"""


def default_nav() -> str:
    from harness.run import DEFAULT_NAV

    return DEFAULT_NAV + " --localize-only"


# --- the scanner ---------------------------------------------------------------------------------


def pp_table(log: LaserLog) -> dict[str, str]:
    """The PP table of a device that measures the log's beams at the log's rate."""
    s = log.scans[0]
    n = len(s.ranges)
    ares = round(2 * math.pi / s.angle_increment)
    if ares < 4:
        raise LogError(f"{log.source}: angle increment {s.angle_increment} rad gives {ares} "
                       "steps per revolution")
    step = 2 * math.pi / ares
    first = round(s.angle_min / step)
    # The quantised steps must land on the recorded beams over the whole sweep.
    slip = abs(first * step - s.angle_min) + (n - 1) * abs(step - s.angle_increment)
    if slip > MAX_STEP_SLIP * step:
        raise LogError(f"{log.source}: beams every {math.degrees(s.angle_increment):.6f} deg "
                       f"from {math.degrees(s.angle_min):.4f} deg do not fit a whole number of "
                       f"steps per revolution ({ares}: off by {slip / step:.2f} step at the end)")
    if n > ares:
        raise LogError(f"{log.source}: {n} beams at {ares} steps per revolution overlap")
    # Real Hokuyos number steps from 0 at the first measurable one when the sweep starts behind
    # the front; AFRT is the front's step.
    amin = max(0, first)
    afrt = amin - first
    amax = amin + n - 1
    dmin = max(MIN_DMIN_MM, round(s.range_min * 1000))
    dmax = min(SCIP_MAX_MM, round(s.range_max * 1000)) if math.isfinite(s.range_max) else SCIP_MAX_MM
    if dmax <= dmin:
        raise LogError(f"{log.source}: range_max {s.range_max} m is not above range_min "
                       f"{s.range_min} m")
    rpm = round(60.0 / log.period_s())
    if rpm < 1:
        raise LogError(f"{log.source}: scan period {log.period_s():.3f} s is too slow to emulate")
    # MODL travels in a SCIP line: printable ASCII without the field terminator ';'.
    stem = "".join(c for c in log.source.stem if c.isascii() and c.isprintable() and c != ";")[:40]
    return {"MODL": f"replay({stem})", "DMIN": str(dmin), "DMAX": str(dmax),
            "ARES": str(ares), "AMIN": str(amin), "AMAX": str(amax), "AFRT": str(afrt),
            "SCAN": str(rpm)}


def scanner_model(log: LaserLog) -> ScannerModel:
    """A custom UTM-30LX-like model with the log's geometry and no range noise (the recorded
    ranges already carry the real device's)."""
    model = ScannerModel.from_pp(pp_table(log), base=UTM_30LX, name="replay")
    return dataclasses.replace(model, noise=RangeNoise(knee_m=math.inf, sigma_near_m=0.0))


class LogSource:
    """The range source of the replayed scanner: the k-th revolution measured gets the ranges of
    recorded scan k (beam times are ignored: the ranges already are what the device saw).
    Past the end of the log every beam is a no-return."""

    def __init__(self, log: LaserLog) -> None:
        self.ranges = [s.valid_ranges() for s in log.scans]
        self.served = 0  # revolutions measured so far

    @property
    def exhausted(self) -> bool:
        return self.served >= len(self.ranges)

    def cast(self, times: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = self.served
        self.served += 1
        n = len(angles)
        if k >= len(self.ranges):
            return np.full(n, np.inf), np.zeros(n, dtype=bool)
        r = self.ranges[k]
        if len(r) != n:
            raise RuntimeError(f"replay scanner asked for {n} beams, scan {k} has {len(r)}")
        return r, np.zeros(n, dtype=bool)


# --- the run -------------------------------------------------------------------------------------


class Replay:
    """The devices of one replay on one lockstep loop; the navigator is started by the caller."""

    def __init__(self, log: LaserLog, link_dir: Path, stall_timeout_s: float = STALL_TIMEOUT_S) -> None:
        self.log = log
        self.stall_timeout_s = stall_timeout_s
        self.clock = SimClock()
        self.loop = EventLoop(self.clock, mode="lockstep")
        self.model = scanner_model(log)
        self.source = LogSource(log)
        self.est_rows: dict[int, tuple[float, float, float, float, float]] = {}
        self._scan_k: int | None = None
        self._answers = 0
        self._gate_wall0: float | None = None
        # Passive: on the ground, never armed; the stub only takes estimates and streams attitude.
        self.vehicle = Vehicle(start=(0.0, 0.0, 0.0, 0.0))
        self.stub = PixhawkStub(self.vehicle, companion=f"serial:{link_dir / 'ttyS1'}",
                                position_source="vision", on_companion_message=self._on_nav_message)
        self.stub.attach(self.loop)
        self.lidar_v = ScipDevice(
            "URG-04LX", self.clock, link=link_dir / "ttyACM1", instant=True,
            source=ScannerView.fixed(FLOOR_WORLD, MOUNT_V, (0.0, 0.0, FLOOR_HEIGHT_M, 0.0, 0.0, 0.0)),
        )
        self.lidar_h = ScipDevice(self.model, self.clock, link=link_dir / "ttyACM0", instant=True,
                                  source=self.source, on_scan_written=self._on_scan)
        # Vertical first: at a shared instant its scan is written before the horizontal one.
        self.loop.add(self.lidar_v)
        self.loop.add(self.lidar_h)
        self.mavlink_path = self.stub.links[0].link.path
        # An estimate is the pose when the sweep passed the scanner's front (as harness/rig.py
        # judges a run): from the recorded stamp, that is this much later (or earlier).
        m, period = self.model, log.period_s()
        front = m.afrt / m.ares * period  # after the sweep's step 0
        self.front_delay_s = (front - m.amin / m.ares * period if log.stamp == "first"
                              else front - period)

    @property
    def answers(self) -> int:
        """Estimates received so far (every VISION_POSITION_ESTIMATE counts)."""
        return self._answers

    def _on_scan(self, dev: ScipDevice, now: float) -> None:
        k = self.source.served - 1  # the revolution just written
        if k >= len(self.log):
            return  # past the end: nothing recorded to answer
        self._scan_k = k
        n0 = self._answers
        self.loop.hold(lambda: self._answers > n0, self.stall_timeout_s, f"scan {k}")

    def _on_nav_message(self, msg: mavlink.MAVLink_message, now: float) -> None:
        if msg.get_type() != "VISION_POSITION_ESTIMATE" or self._scan_k is None:
            return
        self._answers += 1
        k = self._scan_k
        if k not in self.est_rows:
            # NED-style map frame at the MAVLink boundary (CONTRACT.md): back to the map frame,
            # stamped with the recorded time of the scan it answers.
            t = self.log.scans[k].t + self.front_delay_s
            self.est_rows[k] = (t, msg.x, -msg.y, -msg.z, -msg.yaw)

    def _scanner_ready(self, dev: ScipDevice, required: bool) -> bool:
        return dev.streaming or (not required and dev.port.connects == 0)

    def devices_ready(self) -> bool:
        if self._gate_wall0 is None:
            self._gate_wall0 = time.monotonic()
        v_required = time.monotonic() - self._gate_wall0 < VERTICAL_GRACE_S
        return (self._scanner_ready(self.lidar_h, True)
                and self._scanner_ready(self.lidar_v, v_required)
                and self.stub.links[0].link.port.connected)

    def gate(self) -> None:
        """While the navigator sets up its devices simulated time waits, so no recorded scan is
        measured before it listens."""
        if not self.loop.holding and not self.devices_ready():
            self.loop.hold(self.devices_ready, self.stall_timeout_s * 4, "navigator setting up")

    def done(self) -> bool:
        return self.source.exhausted and not self.loop.holding

    def estimate(self) -> Trajectory:
        return Trajectory.from_rows([self.est_rows[k] for k in sorted(self.est_rows)])

    def close(self) -> None:
        for dev in (self.lidar_h, self.lidar_v):
            dev.close()
        self.stub.close()
        self.loop.close()


def drive(rp: Replay, nav: NavProcess) -> str:
    """Run the clock to the end of the log, the navigator's exit, or its silence."""
    loop = rp.loop
    wall0 = time.monotonic()
    stalls_seen, consecutive, answers_seen = 0, 0, 0
    while True:
        rp.gate()
        loop.run_once()
        if rp.done():
            return "end of log"
        code = nav.poll()
        if code is not None:
            for _ in range(3):
                loop.run_once()  # take in what it wrote last
            return f"navigator exited with status {code}"
        if loop.stats.stalls > stalls_seen:
            consecutive += loop.stats.stalls - stalls_seen
            stalls_seen = loop.stats.stalls
            if consecutive >= MAX_CONSECUTIVE_STALLS:
                return f"navigator not answering: {consecutive} lockstep stalls in a row"
        elif rp.answers != answers_seen:
            answers_seen = rp.answers
            consecutive = 0
        connected = rp.lidar_h.port.connects > 0 or rp.stub.links[0].link.port.connects > 0
        if not connected and time.monotonic() - wall0 > OPEN_TIMEOUT_S:
            return f"navigator never opened its devices within {OPEN_TIMEOUT_S:g} s"


# --- scoring -------------------------------------------------------------------------------------


def reference_trajectory(log: LaserLog) -> Trajectory:
    """The log's reference poses as a planar trajectory (z = 0)."""
    p = log.poses if log.poses is not None else np.zeros((0, 4))
    return Trajectory(p[:, 0].copy(), np.column_stack([p[:, 1], p[:, 2], np.zeros(len(p))]),
                      p[:, 3].copy())


def score(reference: Trajectory, estimate: Trajectory) -> dict[str, float | int]:
    """ATE (RMSE, max) and heading error (RMSE, max) of the planar estimate against the reference
    interpolated at the estimate's times, after origin alignment (first pose, SE(3))."""
    inside = np.zeros(len(estimate), dtype=bool)
    if len(reference):
        # Only where the reference is known: it is interpolated, never extrapolated.
        inside = (estimate.t >= reference.t[0]) & (estimate.t <= reference.t[-1])
    est = Trajectory(estimate.t[inside], estimate.xyz[inside].copy(), estimate.yaw[inside])
    est.xyz[:, 2] = 0.0  # the references are planar: height is not scored
    if len(est) < 2 or len(reference) < 2:
        return {"poses_scored": int(len(est)), "ate_rmse_m": math.inf, "ate_max_m": math.inf,
                "heading_rmse_deg": math.inf, "heading_max_deg": math.inf}
    xyz, yaw = reference.at(est.t)
    ref = Trajectory(est.t.copy(), xyz, yaw)
    rmse, mx = metrics.ate(ref, est, align_origin=True)
    _, herr = metrics.heading_errors(ref, est, align_origin=True)
    return {"poses_scored": int(len(est)), "ate_rmse_m": rmse, "ate_max_m": mx,
            "heading_rmse_deg": math.degrees(metrics.rms(herr)),
            "heading_max_deg": math.degrees(float(np.max(np.abs(herr)))) if len(herr) else math.inf}


# --- the command ---------------------------------------------------------------------------------


def replay_log(
    path: Path,
    nav: str | None,
    out: Path | None,
    topic: str | None,
    fmt: str | None,
    max_ate: float = DEFAULT_MAX_ATE_M,
    alpha_deg: float | None = None,
    stall_timeout_s: float = STALL_TIMEOUT_S,
) -> int:
    """Replay `path` into the navigator; exit status 0 pass, 1 fail, 2 bad input. The estimate
    passes when its ATE RMSE is below `max_ate` (m); `alpha_deg` is the wall grid angle given to
    the navigator (default: the recording's own when it says, else 90)."""
    path = Path(path)
    try:
        log = read_log(path, fmt, topic)
        pp = pp_table(log)
    except LogError as e:
        print(f"hil replay-log: {e}", file=sys.stderr)
        return 2
    out = Path(out) if out is not None else REPO / "runs" / f"replay-{path.stem}"
    out.mkdir(parents=True, exist_ok=True)
    workdir = out / "nav"
    workdir.mkdir(exist_ok=True)
    (workdir / "mission.toml").write_text(MISSION_TOML)
    link_dir = Path(tempfile.mkdtemp(prefix="hil-replay-"))
    rate_hz = 1.0 / log.period_s()
    if alpha_deg is None:
        alpha_deg = log.alpha_deg if log.alpha_deg is not None else DEFAULT_ALPHA_DEG
    wall0 = time.monotonic()
    rp: Replay | None = None
    proc: NavProcess | None = None
    end_reason = "not started"
    interrupted = False
    try:
        rp = Replay(log, link_dir, stall_timeout_s)
        values = {
            "lidar_h": str(rp.lidar_h.port.path),
            "lidar_v": str(rp.lidar_v.port.path),
            "mavlink": f"serial:{rp.mavlink_path}:921600",
            "mission": str(workdir / "mission.toml"),
            "alpha": f"{alpha_deg:g}",
            # The contract's rates are 40 and 10 Hz; either makes the navigator ask for every
            # scan (MD skip round(log rate / rate) - 1 = 0) when the log runs below 15 or 60 Hz.
            "rate": "10" if rate_hz < 15.0 else "40",
            "workdir": str(workdir),
        }
        env = {f"HIL_{k.upper()}": v for k, v in values.items()}
        try:
            proc = NavProcess(expand(nav or default_nav(), values), env, workdir)
            proc.start()
        except NavigatorError as e:
            print(f"hil replay-log: {e}", file=sys.stderr)
            return 2
        end_reason = drive(rp, proc)
    except KeyboardInterrupt:
        end_reason, interrupted = "interrupted", True
    finally:
        nav_exit = proc.stop() if proc is not None else None
        if rp is not None:
            rp.close()
        shutil.rmtree(link_dir, ignore_errors=True)
    estimate = rp.estimate() if rp is not None else Trajectory.empty()
    reference = reference_trajectory(log)
    estimate.write_tum(out / "estimate.tum")
    reference.write_tum(out / "reference.tum")
    answered = len(estimate)
    ran = end_reason == "end of log" and answered > 0
    doc: dict = {
        "log": str(path), "scan_topic": log.scan_topic, "pose_topic": log.pose_topic or None,
        "scans": len(log), "answered": answered, "end_reason": end_reason,
        "rate_hz": rate_hz, "alpha_deg": alpha_deg, "pp": pp, "max_ate_m": max_ate, "nav_exit": nav_exit,
        "wall_s": time.monotonic() - wall0,
        "stalls": rp.loop.stats.stalls if rp is not None else 0,
        "notes": log.notes,
        "navigator": proc.command_line if proc is not None else None,
    }
    passed = ran
    if log.poses is not None:
        doc.update(score(reference, estimate))
        passed = ran and doc["ate_rmse_m"] < max_ate
    doc["passed"] = passed
    (out / "metrics.json").write_text(json.dumps(_finite(doc), indent=2, sort_keys=True) + "\n")
    report = _report(doc)
    (out / "report.md").write_text(report)
    print(report, end="")
    if not ran and proc is not None:
        tail = proc.stderr_tail()
        if tail:
            print("navigator stderr (last lines):\n" + tail, file=sys.stderr)
    if interrupted:
        raise KeyboardInterrupt  # after the files are written, as `hil run` does
    return 0 if passed else 1


def _finite(doc: dict) -> dict:
    """JSON has no inf: a score that could not be computed is null."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in doc.items()}


def _report(d: dict) -> str:
    lines = [f"# replay-log {Path(d['log']).name}: {'PASS' if d['passed'] else 'FAIL'}", "",
             f"- scans: {d['scans']} on {d['scan_topic']} at {d['rate_hz']:.2f} Hz, "
             f"answered {d['answered']} ({d['end_reason']})",
             "- emulated PP: " + " ".join(f"{k}={v}" for k, v in d["pp"].items() if k != "MODL"),
             f"- navigator: {d['navigator']}"]
    if d.get("pose_topic"):
        lines += [f"- reference: {d['pose_topic']}, {d['poses_scored']} poses scored "
                  "(planar, origin aligned)",
                  f"- ATE RMSE {d['ate_rmse_m']:.4f} m (bound {d['max_ate_m']:g} m), "
                  f"max {d['ate_max_m']:.4f} m",
                  f"- heading RMSE {d['heading_rmse_deg']:.3f} deg, max {d['heading_max_deg']:.3f} deg"]
    else:
        lines.append("- no reference poses in the log: not scored")
    lines += [f"- note: {n}" for n in d["notes"]]
    lines.append(f"- wall time {d['wall_s']:.1f} s")
    return "\n".join(lines) + "\n"

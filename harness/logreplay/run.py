"""One log replay, from the file to its evidence: the log read (its stamps replaced and its span
cut when asked), the bench built, the navigator started and driven by a session to the end of
the log, the estimate scored (or, without a reference, the map it makes judged), the files
written: the same ones `hil run` writes."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.fixtures import DEFAULT_NAV_LOCALIZE, REPO
from harness.logreplay import files, quality
from harness.logreplay.bench import LogBench
from harness.logreplay.options import ReplayOptions
from harness.logreplay.scanner import pp_table, settle_sweep, sweep_s
from harness.logreplay.score import reference_trajectory, score
from harness.logs import LaserLog, read_log
from harness.record import VERDICT, Recorder
from harness.session import INTERRUPTED, NOT_STARTED, End, EndKind, Session
from harness.trajectory import Trajectory

DEFAULT_ALPHA_DEG = 90.0
DEFAULTS = ReplayOptions()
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


@dataclass
class LogRun:
    """What one replay produced: its metrics document, the report text, where the files are."""

    doc: dict
    report: str
    out: Path
    end: End
    nav_stderr_tail: str = ""

    @property
    def verdict(self) -> str:
        """PASS, FAIL, or UNSCORED (ran to the end, but the log has no reference to score)."""
        return str(self.doc["verdict"])

    @property
    def passed(self) -> bool:
        return self.verdict == "PASS"

    @property
    def ran(self) -> bool:
        return bool(self.doc["ran"])


def load(path: Path, fmt: str | None, topic: str | None,
         opts: ReplayOptions = DEFAULTS) -> tuple[LaserLog, dict[str, str]]:
    """The log (in scan order and cut to --start/--end when asked, its sweep settled) and the PP
    table of its scanner; raises LogError (or UsageError for --sweep-s) with the reason."""
    log = read_log(path, fmt, topic, scan_order_hz=opts.scan_order_hz)
    if opts.start is not None or opts.end is not None:
        log.window(opts.start, opts.end)
    settle_sweep(log, opts.sweep_s)
    return log, pp_table(log)


def replay(log: LaserLog, pp: dict[str, str], path: Path, nav: str | None, out: Path | None,
           opts: ReplayOptions = DEFAULTS) -> LogRun:
    """Replay `log` into the navigator (the reference localize-only by default), score it, write
    the files to `out`. Ctrl-C ends the replay with its files written, then raises
    KeyboardInterrupt."""
    out = Path(out) if out is not None else REPO / "runs" / f"replay-{path.stem}"
    out.mkdir(parents=True, exist_ok=True)
    workdir = out / "nav"
    workdir.mkdir(exist_ok=True)
    (workdir / "mission.toml").write_text(MISSION_TOML)
    rate_hz = 1.0 / log.period_s()
    alpha_deg = opts.alpha_deg
    if alpha_deg is None:
        alpha_deg = log.alpha_deg if log.alpha_deg is not None else DEFAULT_ALPHA_DEG
    wall0 = time.monotonic()
    rec = Recorder(out / "run.mcap", {"replay-log": {
        "log": str(path), "scan_topic": log.scan_topic, "alpha": f"{alpha_deg:g}",
        "time": "simulated seconds; scan k is the k-th revolution of the replayed scanner"}})
    session = Session(workdir, link_prefix="hil-replay-")
    bench: LogBench | None = None
    end = NOT_STARTED
    try:
        try:
            bench = LogBench(log, session.link_dir, opts.stall_timeout_s, recorder=rec,
                             sensors=opts.sensors == "all")
            values = {
                **bench.link_values(),
                "mission": str(workdir / "mission.toml"),
                "alpha": f"{alpha_deg:g}",
                # The contract's rates are 40 and 10 Hz; either makes the navigator ask for every
                # scan (MD skip round(log rate / rate) - 1 = 0) when the log runs below 15 or 60 Hz.
                "rate": "10" if rate_hz < 15.0 else "40",
            }
            session.start(nav or DEFAULT_NAV_LOCALIZE, values)
            rec.add_metadata("navigator", {"command": session.nav.command_line if session.nav else "",
                                           "alpha": f"{alpha_deg:g}"})
            end = session.drive(bench)
        except KeyboardInterrupt:
            end = INTERRUPTED
        finally:
            nav_exit = session.close(bench, interrupted=end.kind is EndKind.INTERRUPTED)
        result = _conclude(log, pp, path, out, bench, session, end, nav_exit, rate_hz,
                           alpha_deg, opts, rec, wall0)
    finally:
        rec.finish()
    if end.kind is EndKind.INTERRUPTED:
        raise KeyboardInterrupt  # after the files are written, as `hil run` does
    return result


def _conclude(log: LaserLog, pp: dict[str, str], path: Path, out: Path, bench: LogBench | None,
              session: Session, end: End, nav_exit: int | None, rate_hz: float, alpha_deg: float,
              opts: ReplayOptions, rec: Recorder, wall0: float) -> LogRun:
    estimate = bench.estimate() if bench is not None else Trajectory.empty()
    est_rows = bench.est_rows if bench is not None else {}
    reference = reference_trajectory(log)
    estimate.write_tum(out / "estimate.tum")
    reference.write_tum(out / "reference.tum")
    answered = len(estimate)
    ran = end.kind is EndKind.END_OF_LOG and answered > 0
    gyro = "none (the stub says so)"
    if bench is not None and bench.has_gyro and bench.motion is not None:
        gyro = bench.motion.source
    elif opts.sensors == "laser-only":
        gyro += "; withheld by --sensors laser-only"
    doc: dict = {
        "log": str(path), "scan_topic": log.scan_topic, "pose_topic": log.pose_topic or None,
        "odometry_topic": log.odometry_topic or None, "imu_topic": log.imu_topic or None,
        "sensors": opts.sensors, "gyro": gyro,
        "scans": len(log), "answered": answered, "end_reason": end.text, "ran": ran,
        "rate_hz": rate_hz, "sweep_s": sweep_s(log), "sweep_source": log.sweep_source,
        "alpha_deg": alpha_deg, "pp": pp, "max_ate_m": opts.max_ate_m,
        "nav_exit": nav_exit, "stalls": bench.loop.stats.stalls if bench is not None else 0,
        "notes": list(log.notes),
        "timestamps": ("recorded" if opts.scan_order_hz is None
                       else f"scan-order {opts.scan_order_hz:g} Hz"),
        "navigator": session.nav.command_line if session.nav is not None else None,
    }
    stderr_text = session.nav.stderr_path.read_text(errors="replace") if session.nav is not None else ""
    cost = files.navigator_cost_ms(stderr_text)
    doc["cost_median_ms"], doc["cost_p99_ms"] = cost if cost is not None else (None, None)
    scored = log.poses is not None
    if scored:
        doc.update(score(reference, estimate))
    points, labels = quality.map_points(log, est_rows)
    doc.update(quality.map_quality(points, labels))
    times = np.array([s.t for s in log.scans])
    src, traj = ("reference poses", reference) if scored else ("estimate", estimate)
    doc["step_m"], doc["step_deg"] = quality.median_steps(traj, times)
    doc["step_source"] = src
    warning = quality.sparse_warning(doc["step_m"], doc["step_deg"], src)
    doc["warnings"] = [warning] if warning else []
    if warning:
        print(f"hil replay-log: warning: {warning}", file=sys.stderr)
    if not ran:
        verdict = "FAIL"
    elif not scored:
        verdict = "UNSCORED"
    else:
        verdict = "PASS" if doc["ate_rmse_m"] < opts.max_ate_m else "FAIL"
    doc["verdict"] = verdict
    doc["passed"] = verdict == "PASS"
    doc["wall_s"] = time.monotonic() - wall0
    doc["files"] = {k: str(out / v) for k, v in (
        ("report", "report.md"), ("metrics", "metrics.json"), ("junit", "junit.xml"),
        ("picture", "replay.png"), ("recording", "run.mcap"), ("estimate", "estimate.tum"),
        ("reference", "reference.tum"))}
    _record_reference(rec, log, bench)
    rec.json(VERDICT, bench.clock.now if bench is not None else 0.0, files._finite(
        {k: doc.get(k) for k in ("verdict", "ate_rmse_m", "heading_rmse_deg", "map_median_m",
                                 "map_crisp", "answered", "scans", "end_reason")}))
    title = f"replay-log {Path(path).name}: {verdict}"
    files.write_picture(out / "replay.png", title, files.aligned_reference(reference, estimate),
                        estimate, points)
    files.write_metrics(out / "metrics.json", doc)
    files.write_junit(out / "junit.xml", doc)
    report = files.report_text(doc)
    (out / "report.md").write_text(report)
    tail = session.nav.stderr_tail() if session.nav is not None else ""
    return LogRun(doc, report, out, end, tail)


def _record_reference(rec: Recorder, log: LaserLog, bench: LogBench | None) -> None:
    """The reference pose of each replayed scan, at the simulated time the scan was written
    (in the log's own frame: Foxglove shows it beside the estimate, origin apart)."""
    if log.poses is None or bench is None:
        return
    ref = reference_trajectory(log)
    for k, t_sim in sorted(bench.scan_sim_t.items()):
        t = log.scans[k].t + bench.front_delay_s
        if ref.t[0] <= t <= ref.t[-1]:
            (xyz,), (yaw,) = ref.at(np.array([t]))
            rec.pose("/reference/pose", t_sim, "log", tuple(float(v) for v in xyz),
                     (0.0, 0.0, float(yaw)))

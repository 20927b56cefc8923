"""One log replay, from the file to its evidence: the log read, the bench built, the navigator
started and driven by a session to the end of the log, the estimate scored, the files written."""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

from harness.fixtures import DEFAULT_NAV_LOCALIZE, REPO
from harness.logreplay.bench import STALL_TIMEOUT_S, LogBench
from harness.logreplay.scanner import pp_table
from harness.logreplay.score import reference_trajectory, score
from harness.logs import LaserLog, read_log
from harness.session import INTERRUPTED, NOT_STARTED, End, EndKind, Session
from harness.trajectory import Trajectory

DEFAULT_MAX_ATE_M = 0.5
DEFAULT_ALPHA_DEG = 90.0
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
    def passed(self) -> bool:
        return bool(self.doc["passed"])

    @property
    def ran(self) -> bool:
        return self.end.kind is EndKind.END_OF_LOG and self.doc["answered"] > 0


def load(path: Path, fmt: str | None, topic: str | None) -> tuple[LaserLog, dict[str, str]]:
    """The log and the PP table of its scanner; raises LogError with the reason."""
    log = read_log(path, fmt, topic)
    return log, pp_table(log)


def replay(log: LaserLog, pp: dict[str, str], path: Path, nav: str | None, out: Path | None,
           max_ate: float = DEFAULT_MAX_ATE_M, alpha_deg: float | None = None,
           stall_timeout_s: float = STALL_TIMEOUT_S) -> LogRun:
    """Replay `log` into the navigator (the reference localize-only by default), score it, write
    estimate.tum, reference.tum, metrics.json and report.md to `out`. Ctrl-C ends the replay
    with its files written, then raises KeyboardInterrupt."""
    out = Path(out) if out is not None else REPO / "runs" / f"replay-{path.stem}"
    out.mkdir(parents=True, exist_ok=True)
    workdir = out / "nav"
    workdir.mkdir(exist_ok=True)
    (workdir / "mission.toml").write_text(MISSION_TOML)
    rate_hz = 1.0 / log.period_s()
    if alpha_deg is None:
        alpha_deg = log.alpha_deg if log.alpha_deg is not None else DEFAULT_ALPHA_DEG
    wall0 = time.monotonic()
    session = Session(workdir, link_prefix="hil-replay-")
    bench: LogBench | None = None
    end = NOT_STARTED
    try:
        bench = LogBench(log, session.link_dir, stall_timeout_s)
        values = {
            **bench.link_values(),
            "mission": str(workdir / "mission.toml"),
            "alpha": f"{alpha_deg:g}",
            # The contract's rates are 40 and 10 Hz; either makes the navigator ask for every
            # scan (MD skip round(log rate / rate) - 1 = 0) when the log runs below 15 or 60 Hz.
            "rate": "10" if rate_hz < 15.0 else "40",
        }
        session.start(nav or DEFAULT_NAV_LOCALIZE, values)
        end = session.drive(bench)
    except KeyboardInterrupt:
        end = INTERRUPTED
    finally:
        nav_exit = session.close(bench)
    estimate = bench.estimate() if bench is not None else Trajectory.empty()
    reference = reference_trajectory(log)
    estimate.write_tum(out / "estimate.tum")
    reference.write_tum(out / "reference.tum")
    answered = len(estimate)
    ran = end.kind is EndKind.END_OF_LOG and answered > 0
    doc: dict = {
        "log": str(path), "scan_topic": log.scan_topic, "pose_topic": log.pose_topic or None,
        "scans": len(log), "answered": answered, "end_reason": end.text,
        "rate_hz": rate_hz, "alpha_deg": alpha_deg, "pp": pp, "max_ate_m": max_ate, "nav_exit": nav_exit,
        "wall_s": time.monotonic() - wall0,
        "stalls": bench.loop.stats.stalls if bench is not None else 0,
        "notes": log.notes,
        "navigator": session.nav.command_line if session.nav is not None else None,
    }
    passed = ran
    if log.poses is not None:
        doc.update(score(reference, estimate))
        passed = ran and doc["ate_rmse_m"] < max_ate
    doc["passed"] = passed
    (out / "metrics.json").write_text(json.dumps(_finite(doc), indent=2, sort_keys=True) + "\n")
    report = _report(doc)
    (out / "report.md").write_text(report)
    tail = session.nav.stderr_tail() if session.nav is not None else ""
    result = LogRun(doc, report, out, end, tail)
    if end.kind is EndKind.INTERRUPTED:
        raise KeyboardInterrupt  # after the files are written, as `hil run` does
    return result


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

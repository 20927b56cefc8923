"""A run's verdict, report files and PNG rebuilt from its recording alone (the poses it holds and
the scenario named in its metadata)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from harness.fixtures import find_scenario
from harness.judge import Evidence, Verdict, judge
from harness.mission import mission_path_map, waypoint_yaws_map
from harness.plots import write_run_png
from harness.record import ESTIMATE, TRUTH, read_run
from harness.report import timing, write_junit, write_markdown, write_metrics
from harness.trajectory import Trajectory


def rebuild(recording: Path, out: Path | None) -> tuple[Verdict, str, dict[str, str]]:
    """(verdict, title, files written) for `recording`, into `out` (default: beside it)."""
    out = out or recording.parent / "rebuilt"
    out.mkdir(parents=True, exist_ok=True)
    rec = read_run(recording)
    sc = find_scenario(rec.metadata["scenario"]["path"])
    frame = sc.map_frame

    def to_map(rows: list[tuple[float, float, float, float, float]]) -> Trajectory:
        tr = Trajectory.from_rows(rows)
        if len(tr):
            tr.xyz = frame.world_to_map(tr.xyz)
            tr.yaw = np.asarray(frame.yaw_world_to_map(tr.yaw), float)
        return tr

    truth, est = to_map(rec.poses[TRUTH]), to_map(rec.poses[ESTIMATE])
    recorded = (rec.verdict or {}).get("metrics", {})
    ev = Evidence(truth, est, mission_path_map(sc), math.radians(sc.navigator.alpha_deg),
                  landed=bool(recorded.get("landed", False)), disarmed=bool(recorded.get("disarmed", False)),
                  collisions=recorded.get("collisions", []) or [], stalls=int(recorded.get("stalls", 0) or 0),
                  sim_time_s=float(truth.t[-1]) if len(truth) else 0.0,
                  waypoint_yaw=waypoint_yaws_map(sc), estimate_only=sc.estimate_only,
                  fault_at_s=min((float(f["at_s"]) for f in sc.faults), default=None),
                  setpoints=int(recorded.get("setpoints", 0) or 0),
                  commands=int(recorded.get("commands", 0) or 0))
    if rec.stamps is not None and len(rec.stamps["estimate"]) == len(est):
        ev.estimate_stamps = np.array(rec.stamps["estimate"], float)
        ev.scan_times = np.array(rec.stamps["scans"], float)
    verdict = judge(ev, sc.criteria.judged())
    truth.write_tum(out / "truth.tum")
    est.write_tum(out / "estimate.tum")
    write_metrics(out / "metrics.json", verdict, {"scenario": sc.name, "rebuilt_from": str(recording)})
    write_junit(out / "junit.xml", verdict, sc.name, ev.sim_time_s, None)
    write_run_png(sc, ev, None, out / "flight.png")
    files = {k: str(out / v) for k, v in (("report", "report.md"), ("png", "flight.png"), ("metrics", "metrics.json"))}
    write_markdown(out / "report.md", verdict, f"{sc.name} (rebuilt from {recording.name})", files,
                   timing(ev.sim_time_s, None))
    return verdict, f"{sc.name}: rebuilt from {recording}", files

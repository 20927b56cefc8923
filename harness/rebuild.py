"""`hil report RUN.mcap`: rebuild the verdict, the report files and the PNG from a recording
alone (the poses it holds and the scenario named in its metadata)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from mcap.reader import make_reader

from harness.frames import mission_path_map, scenario_map_frame
from harness.judge import Evidence, judge
from harness.plots import write_run_png
from harness.report import table, write_junit, write_markdown, write_metrics
from harness.run import _criteria, find_scenario
from harness.trajectory import Trajectory


def _yaw(q: object) -> float:
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def rebuild_report(recording: Path, out: Path | None) -> int:
    out = out or recording.parent / "rebuilt"
    out.mkdir(parents=True, exist_ok=True)
    rows: dict[str, list[tuple[float, float, float, float, float]]] = {"/truth/pose": [], "/estimate/pose": []}
    verdict_doc = None
    with open(recording, "rb") as f:
        reader = make_reader(f)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        for _s, ch, msg in reader.iter_messages(topics=[*rows, "/verdict"]):
            if ch.topic == "/verdict":
                verdict_doc = json.loads(msg.data)
                continue
            p = PoseInFrame.FromString(msg.data)
            rows[ch.topic].append((msg.log_time / 1e9, p.pose.position.x, p.pose.position.y,
                                   p.pose.position.z, _yaw(p.pose.orientation)))
    sc = find_scenario(meta["scenario"]["path"])
    frame = scenario_map_frame(sc)

    def to_map(r: list[tuple[float, float, float, float, float]]) -> Trajectory:
        tr = Trajectory.from_rows(sorted(dict((x[0], x) for x in r).values()))  # time order, no repeats
        if len(tr):
            tr.xyz = frame.world_to_map(tr.xyz)
            tr.yaw = np.asarray(frame.yaw_world_to_map(tr.yaw), float)
        return tr

    truth, est = to_map(rows["/truth/pose"]), to_map(rows["/estimate/pose"])
    path = mission_path_map(sc)
    recorded = (verdict_doc or {}).get("metrics", {})
    ev = Evidence(truth, est, path, math.radians(sc.navigator.alpha_deg),
                  landed=bool(recorded.get("landed", False)), disarmed=bool(recorded.get("disarmed", False)),
                  collisions=recorded.get("collisions", []) or [], stalls=int(recorded.get("stalls", 0) or 0),
                  sim_time_s=float(truth.t[-1]) if len(truth) else 0.0)
    verdict = judge(ev, _criteria(sc))
    truth.write_tum(out / "truth.tum")
    est.write_tum(out / "estimate.tum")
    write_metrics(out / "metrics.json", verdict, {"scenario": sc.name, "rebuilt_from": str(recording)})
    write_junit(out / "junit.xml", verdict, sc.name, ev.sim_time_s)
    write_run_png(sc, ev, None, out / "flight.png")
    files = {k: str(out / v) for k, v in (("report", "report.md"), ("png", "flight.png"), ("metrics", "metrics.json"))}
    write_markdown(out / "report.md", verdict, f"{sc.name} (rebuilt from {recording.name})", files)
    print(table(verdict, f"{sc.name}: rebuilt from {recording}"))
    for k, v in files.items():
        print(f"  {k}: {v}")
    return 0 if verdict.passed else 1

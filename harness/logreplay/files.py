"""A replay written down like a run: report.md, metrics.json, junit.xml and the picture (the
reference path aligned to the estimate's origin, the estimate, the map rebuilt from the scans at
the estimated poses). The navigator's per-scan cost comes from what it printed on stderr."""

from __future__ import annotations

import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from harness.render import render_world
from harness.trajectory import Trajectory
from harness.world.model import World

# Per-scan cost lines: orthonav's ("median N us, p99 N us") and the peers' ("matcher median
# X ms, p99 Y ms"), as tools/bench.py reads them.
COST_PATTERNS = ((re.compile(r"median (\d+) us, p99 (\d+) us"), 1e-3),
                 (re.compile(r"matcher median ([\d.]+) ms, p99 ([\d.]+) ms"), 1.0))
# The picture's map keeps at most this many points.
PICTURE_POINTS = 40_000


def navigator_cost_ms(stderr_text: str) -> tuple[float, float] | None:
    """(median, p99) per-scan cost in ms the navigator reported at exit, if it did."""
    for pattern, scale in COST_PATTERNS:
        m = pattern.search(stderr_text)
        if m:
            return float(m.group(1)) * scale, float(m.group(2)) * scale
    return None


def aligned_reference(reference: Trajectory, estimate: Trajectory) -> np.ndarray:
    """The reference's x, y moved onto the estimate's frame by the rigid transform that puts
    the first estimated pose inside the reference's span on the reference's (the scoring's
    origin alignment), for drawing both in one frame."""
    if len(reference) < 2 or not len(estimate):
        return np.zeros((0, 2))
    inside = np.flatnonzero((estimate.t >= reference.t[0]) & (estimate.t <= reference.t[-1]))
    if not len(inside):
        return np.zeros((0, 2))
    i = inside[0]
    (r0,), (ry0,) = reference.at(estimate.t[i:i + 1])
    e0, ey0 = estimate.xyz[i], estimate.yaw[i]
    d = ey0 - ry0
    c, s = math.cos(d), math.sin(d)
    p = reference.xyz[:, :2] - r0[:2]
    return np.column_stack([e0[0] + c * p[:, 0] - s * p[:, 1], e0[1] + s * p[:, 0] + c * p[:, 1]])


def write_picture(path: Path, title: str, reference_xy: np.ndarray, estimate: Trajectory,
                  points: np.ndarray) -> Path:
    paths: dict[str, np.ndarray] = {}
    if len(reference_xy):
        paths["reference (aligned)"] = reference_xy
    if len(estimate):
        paths["estimate"] = estimate.xyz[:, :2]
    step = max(1, len(points) // PICTURE_POINTS)
    return render_world(World(name=title), path, paths=paths, scan_points=points[::step],
                        title=title)


def write_metrics(path: Path, doc: dict) -> None:
    path.write_text(json.dumps(_finite(doc), indent=2, sort_keys=True) + "\n")


def _finite(x: object) -> object:
    """JSON has no inf or nan: a figure that could not be computed is null."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    return x


def write_junit(path: Path, doc: dict) -> None:
    """One test case per check: the replay ran to the end of the log, and the ATE bound (skipped
    when the log has no reference: UNSCORED)."""
    name = f"replay-log {Path(doc['log']).name}"
    cases: list[tuple[str, str | None, bool]] = [
        ("ran to the end of the log", None if doc["ran"] else doc["end_reason"], False)]
    if doc["verdict"] == "UNSCORED" or doc.get("ate_rmse_m") is None:
        cases.append(("ATE RMSE", None, True))
    else:
        ok = doc["ate_rmse_m"] < doc["max_ate_m"]
        cases.append(("ATE RMSE", None if ok else
                      f"{doc['ate_rmse_m']:.4g} m not < {doc['max_ate_m']:g} m", False))
    ts = ET.Element("testsuite", name=name, tests=str(len(cases)),
                    failures=str(sum(1 for _, f, _ in cases if f)),
                    skipped=str(sum(1 for *_, s in cases if s)), time=f"{doc['wall_s']:.3f}")
    for case, failure, skipped in cases:
        el = ET.SubElement(ts, "testcase", classname=name, name=case)
        if skipped:
            ET.SubElement(el, "skipped", message="the log has no reference poses: UNSCORED")
        elif failure:
            ET.SubElement(el, "failure", message=failure)
    ET.ElementTree(ts).write(path, encoding="utf-8", xml_declaration=True)


def _f(v: float | None, fmt: str) -> str:
    return "n/a" if v is None or not math.isfinite(v) else format(v, fmt)


def report_text(d: dict) -> str:
    lines = [f"# replay-log {Path(d['log']).name}: {d['verdict']}", "",
             f"- scans: {d['scans']} on {d['scan_topic']} at {d['rate_hz']:.2f} Hz, "
             f"answered {d['answered']} ({d['end_reason']})",
             "- emulated PP: " + " ".join(f"{k}={v}" for k, v in d["pp"].items() if k != "MODL"),
             f"- sweep (one revolution, as declared): {d['sweep_s'] * 1000:.2f} ms, from "
             f"{d['sweep_source']}",
             f"- navigator: {d['navigator']}",
             f"- gyro: {d['gyro']}"]
    if d.get("cost_median_ms") is not None:
        lines.append(f"- navigator cost per scan: median {d['cost_median_ms']:.3f} ms, "
                     f"p99 {d['cost_p99_ms']:.3f} ms (as it reported)")
    if d["verdict"] != "UNSCORED" and d.get("pose_topic"):
        lines += [f"- reference: {d['pose_topic']}, {d['poses_scored']} poses scored "
                  "(planar, origin aligned)",
                  f"- ATE RMSE {_f(d.get('ate_rmse_m'), '.4f')} m (bound {d['max_ate_m']:g} m), "
                  f"max {_f(d.get('ate_max_m'), '.4f')} m",
                  f"- heading RMSE {_f(d.get('heading_rmse_deg'), '.3f')} deg, "
                  f"max {_f(d.get('heading_max_deg'), '.3f')} deg",
                  "- relative error over 1 m of path: "
                  f"{_f(d.get('rpe_1m_m'), '.4f')} m, {_f(d.get('rpe_1m_deg'), '.3f')} deg (mean)"]
    else:
        lines.append("- no reference poses in the log: UNSCORED (exit status 3); judge it by the "
                     "map below")
    lines.append(f"- map from the estimate (no reference needed): median point-to-map distance "
                 f"{_f(d.get('map_median_m'), '.3f')} m per scan (p90 "
                 f"{_f(d.get('map_p90_m'), '.3f')} m), crispness {_f(d.get('map_crisp'), '.3f')} "
                 "(fraction of map points with another scan's point within 5 cm)")
    lines.append(f"- median step between scans: {_f(d.get('step_m'), '.3f')} m, "
                 f"{_f(d.get('step_deg'), '.2f')} deg (from the {d.get('step_source', 'n/a')})")
    lines += [f"- warning: {w}" for w in d["warnings"]]
    lines += [f"- note: {n}" for n in d["notes"]]
    lines.append(f"- wall time {d['wall_s']:.1f} s")
    lines += ["", "## Files", ""] + [f"- {k}: `{v}`" for k, v in d["files"].items()]
    return "\n".join(lines) + "\n"

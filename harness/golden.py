"""Golden trajectories: the reference navigator's accepted lockstep run per scenario.

`golden/<scenario>/` holds truth.tum, estimate.tum, metrics.json, versions.json and HISTORY.md
(one entry per update with its reason). Files here are only ever written by `update`, from a run.
A run passes the golden check when its trajectories stay within the scenario's tolerance of the
golden ones over time and no metric is worse than golden by more than its tolerance.
"""

from __future__ import annotations

import datetime as dt
import json
import math
import shutil
from pathlib import Path

import numpy as np

from harness.judge import Line
from harness.trajectory import Trajectory

GOLDEN_ROOT = Path(__file__).resolve().parent.parent / "golden"
FILES = ("truth.tum", "estimate.tum", "metrics.json", "versions.json")
# Metrics compared against golden, each "lower is better".
COMPARED = ("ate_rmse_m", "ate_max_m", "heading_rmse_deg", "height_rmse_m", "tracking_rmse_m")
DEFAULT_TOLERANCE = {
    "trajectory_m": 0.05,
    "ate_rmse_m": 0.02,
    "ate_max_m": 0.05,
    "heading_rmse_deg": 0.5,
    "height_rmse_m": 0.02,
    "tracking_rmse_m": 0.05,
}


def golden_dir(scenario_name: str, root: Path = GOLDEN_ROOT) -> Path:
    return root / scenario_name


def deviation(run: Trajectory, gold: Trajectory) -> tuple[float, float]:
    """Largest distance between two trajectories over their common time span, and when."""
    if len(run) < 2 or len(gold) < 2:
        return math.inf, 0.0
    lo, hi = max(run.t[0], gold.t[0]), min(run.t[-1], gold.t[-1])
    t = run.t[(run.t >= lo) & (run.t <= hi)]
    if len(t) == 0:
        return math.inf, 0.0
    a, _ = run.at(t)
    b, _ = gold.at(t)
    d = np.linalg.norm(a - b, axis=1)
    i = int(np.argmax(d))
    return float(d[i]), float(t[i])


def compare(run_dir: Path, gold: Path, tolerance: dict | None = None) -> list[Line]:
    tol = {**DEFAULT_TOLERANCE, **(tolerance or {})}
    if not (gold / "metrics.json").exists():
        return [Line("golden", "missing", str(gold), False, "no golden run: `hil golden update`")]
    lines = []
    for name in ("truth", "estimate"):
        d, at = deviation(Trajectory.read_tum(run_dir / f"{name}.tum"), Trajectory.read_tum(gold / f"{name}.tum"))
        lines.append(
            Line(f"golden_{name}_deviation_m", round(d, 4), f"<= {tol['trajectory_m']}", d <= tol["trajectory_m"],
                 "" if d <= tol["trajectory_m"] else f"largest at t={at:.2f}s")
        )
    run_m = json.loads((run_dir / "metrics.json").read_text())["metrics"]
    gold_m = json.loads((gold / "metrics.json").read_text())["metrics"]
    for key in COMPARED:
        r, g = _num(run_m.get(key)), _num(gold_m.get(key))
        bound = g + tol[key]
        lines.append(Line(f"golden_{key}", round(r, 4), f"<= golden {g:.4g} + {tol[key]}", r <= bound))
    return lines


def _num(v: object) -> float:
    if isinstance(v, int | float):
        return float(v)
    return math.inf


def update(run_dir: Path, gold: Path, why: str, versions: dict) -> None:
    """Accept a run as golden. Only a run's own files are copied; the reason is kept."""
    if not why.strip():
        raise ValueError("a golden update needs a reason (--why)")
    gold.mkdir(parents=True, exist_ok=True)
    for name in FILES[:3]:
        shutil.copyfile(run_dir / name, gold / name)
    (gold / "versions.json").write_text(json.dumps(versions, indent=2, sort_keys=True) + "\n")
    stamp = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    with open(gold / "HISTORY.md", "a") as f:
        f.write(f"- {stamp}: {why.strip()} ({versions.get('orthonav', 'orthonav ?')}, "
                f"commit {versions.get('commit', '?')})\n")

"""The acceptance battery a team runs on the exact build it will fly.

The battery is a TOML list (`fixtures/preflight.toml`): every fixture scenario at least once,
optionally with a different seed or mode. Every scenario is validated before any flies.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from harness.fixtures import REPO, find_scenario
from harness.pool import Flight, fly_all
from harness.run import RunOptions
from harness.scenario import ScenarioError

DEFAULT_BATTERY = REPO / "fixtures" / "preflight.toml"
RUN_KEYS = ("scenario", "seed", "mode")


@dataclass
class BatteryRun:
    scenario: str
    seed: int
    result: Flight


def load_battery(path: Path) -> list[dict]:
    """The battery's runs, each {"scenario": name or path, "seed"?, "mode"?}; a run with `glob`
    instead of `scenario` stands for every scenario file it matches (relative to the battery
    file, in name order), such as the whole fault catalogue."""
    try:
        doc = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ScenarioError(f"{path}: {e}") from None
    runs = doc.get("run")
    if not isinstance(runs, list) or not runs:
        raise ScenarioError(f"{path}: expected one or more [[run]] tables with a `scenario` key")
    out = []
    for i, r in enumerate(runs):
        if not isinstance(r, dict) or ("scenario" in r) == ("glob" in r):
            raise ScenarioError(f"{path}: run[{i}]: expected one of the keys `scenario` or `glob`")
        unknown = set(r) - set(RUN_KEYS) - {"glob"}
        if unknown:
            raise ScenarioError(f"{path}: run[{i}]: unknown key {sorted(unknown)[0]!r}; expected {', '.join(RUN_KEYS)}, glob")
        if "glob" in r:
            files = sorted(path.parent.glob(str(r["glob"])))
            if not files:
                raise ScenarioError(f"{path}: run[{i}]: glob {r['glob']!r} matches no scenario file")
            out += [{**{k: v for k, v in r.items() if k != "glob"}, "scenario": str(f)} for f in files]
        else:
            out.append(r)
    return out


def run_battery(nav: str | None, battery: Path | None, out: Path | None,
                workers: int = 1) -> list[BatteryRun]:
    """Every run of the battery, `workers` at a time, in the battery's order."""
    path = battery or DEFAULT_BATTERY
    runs = load_battery(path)
    scenarios = [find_scenario(r["scenario"]) for r in runs]  # all validated before any flies
    out = out or REPO / "runs" / "preflight"
    jobs = []
    for r, sc in zip(runs, scenarios, strict=True):
        seed = r.get("seed", sc.seed)
        jobs.append((sc, RunOptions(nav=nav, seed=r.get("seed"), mode=r.get("mode"),
                                    out=out / f"{sc.name}-{seed}", quiet=True)))
    flights = fly_all(jobs, workers)
    return [BatteryRun(sc.name, r.get("seed", sc.seed), f)
            for r, sc, f in zip(runs, scenarios, flights, strict=True)]

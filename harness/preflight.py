"""`hil preflight`: the acceptance battery a team runs on the exact build it will fly.

The battery is a TOML list (`fixtures/preflight.toml`): every fixture scenario at least once,
optionally with a different seed or mode. One table, one exit status.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from harness.run import REPO, RunOptions, find_scenario, run_scenario
from harness.scenario import ScenarioError

DEFAULT_BATTERY = REPO / "fixtures" / "preflight.toml"


def load_battery(path: Path) -> list[dict]:
    try:
        doc = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ScenarioError(f"{path}: {e}") from None
    runs = doc.get("run")
    if not isinstance(runs, list) or not runs:
        raise ScenarioError(f"{path}: expected one or more [[run]] tables with a `scenario` key")
    for i, r in enumerate(runs):
        if not isinstance(r, dict) or "scenario" not in r:
            raise ScenarioError(f"{path}: run[{i}]: missing key `scenario`")
        unknown = set(r) - {"scenario", "seed", "mode"}
        if unknown:
            raise ScenarioError(f"{path}: run[{i}]: unknown key {sorted(unknown)[0]!r}; expected scenario, seed, mode")
    return runs


def run_preflight(nav: str | None, battery: str | None, out: Path | None) -> int:
    path = Path(battery) if battery else DEFAULT_BATTERY
    runs = load_battery(path)
    scenarios = [find_scenario(r["scenario"]) for r in runs]  # all validated before any flies
    out = out or REPO / "runs" / "preflight"
    rows = []
    for r, sc in zip(runs, scenarios, strict=True):
        res = run_scenario(sc, RunOptions(nav=nav, seed=r.get("seed"), mode=r.get("mode"),
                                          out=out / f"{sc.name}-{r.get('seed', sc.seed)}", quiet=True))
        failed = ", ".join(x.criterion for x in res.verdict.failures())
        rows.append((sc.name, str(r.get("seed", sc.seed)), "PASS" if res.passed else "FAIL",
                     f"{res.metrics.get('ate_rmse_m', float('inf')):.3f}", failed or "-", str(res.out)))
    head = ("scenario", "seed", "result", "ate_rmse_m", "failed criteria", "output")
    widths = [max(len(x[i]) for x in [head, *rows]) for i in range(len(head))]
    for row in [head, *rows]:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)))
    passed = all(r[2] == "PASS" for r in rows)
    print(f"preflight: {'PASS' if passed else 'FAIL'} ({sum(r[2] == 'PASS' for r in rows)}/{len(rows)})")
    return 0 if passed else 1

"""Fixture bounds from what the reference navigator does (docs/SCENARIOS.md 2.1).

`python tools/bounds.py [NAME ...] [-j N]` flies each scenario (default: every run of the
acceptance battery) at its own seed and four others (two others for a fault scenario), takes the
worst figure of each bound the scenario sets over the seeds the reference passes, and prints,
per bound, the current value, that worst figure, the bound the rules give (the multiple, never
below the floor) and whether the current one is looser or tighter. Its last lines are the
`[criteria]` lines to paste, in the fixtures' comment style. It writes no file: a bound changes
by hand, with the figure it comes from in its comment. Exit status 1 when a current bound is
looser than the rules give, or tighter than the reference's own worst.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from harness.criteria import BY_NAME  # noqa: E402
from harness.fixtures import find_scenario  # noqa: E402
from harness.pool import Flight, default_jobs, fly_all  # noqa: E402
from harness.preflight import DEFAULT_BATTERY, load_battery  # noqa: E402
from harness.run import RunOptions  # noqa: E402
from harness.scenario import Scenario  # noqa: E402

# criterion -> (multiple of the reference's worst, floor): docs/SCENARIOS.md 2.1.
RULES: dict[str, tuple[float, float]] = {
    "ate_rmse_m": (2.0, 0.03), "ate_max_m": (2.0, 0.05),
    "heading_rmse_deg": (2.0, 0.5), "heading_max_deg": (2.0, 1.0),
    "height_rmse_m": (2.0, 0.02),
    "tracking_rmse_m": (2.0, 0.05), "tracking_max_m": (2.0, 0.10), "landing_error_m": (2.0, 0.10),
    "yaw_error_max_deg": (2.0, 2.0), "stamp_error_max_ms": (2.0, 2.0),
    "hold_within_s": (1.5, 2.0), "land_within_s": (1.5, 5.0),
}
OTHER_SEEDS = (1001, 1002, 1003, 1004)
FAULT_OTHER_SEEDS = (1001, 1002)


def seeds_of(sc: Scenario) -> list[int]:
    others = FAULT_OTHER_SEEDS if sc.faults else OTHER_SEEDS
    return [sc.seed, *others]


def round_up(v: float) -> float:
    """Two significant digits, upwards: a bound never lands below the figure it comes from."""
    if v <= 0 or not math.isfinite(v):
        return v
    scale = 10 ** (math.floor(math.log10(v)) - 1)
    return math.ceil(v / scale - 1e-9) * scale


def proposed(criterion: str, worst: float) -> float:
    multiple, floor = RULES[criterion]
    return max(floor, round_up(multiple * worst))


def judged_bounds(sc: Scenario) -> list[str]:
    """The bounds the scenario sets that the rules cover."""
    return [name for name, value in sc.criteria.values if name in RULES and value is not None]


def report(sc: Scenario, flights: list[tuple[int, Flight]]) -> tuple[list[str], bool]:
    """The scenario's table and paste lines, and whether its bounds keep the rules."""
    passed = [(s, f) for s, f in flights if f.passed]
    failed = [s for s, f in flights if not f.passed]
    lines = [f"{sc.name}: seeds {', '.join(str(s) for s, _ in flights)}"
             + (f"; the reference fails seed(s) {', '.join(map(str, failed))}, left out" if failed else "")]
    ok = True
    paste = []
    for name in judged_bounds(sc):
        metric = BY_NAME[name].metric or name
        values = [float(f.metrics[metric]) for _, f in passed
                  if isinstance(f.metrics.get(metric), int | float) and math.isfinite(f.metrics[metric])]
        current = float(sc.criteria.get(name))  # type: ignore[arg-type]
        if not values:
            lines.append(f"  {name:20s} current {current:<8g} no figure from a passing seed")
            continue
        worst = max(values)
        rule = proposed(name, worst)
        state = "ok"
        if current > rule * 1.05:
            state, ok = "looser than the rules", False
        elif current < worst:
            state, ok = "tighter than the reference's own worst", False
        multiple, floor = RULES[name]
        lines.append(f"  {name:20s} current {current:<8g} worst {worst:<10.3g} rules {rule:<8g} {state}")
        why = f"reference {worst:.3g}, x{multiple:g}" + (f" (floor {floor:g})" if rule == floor else "")
        paste.append(f"{name} = {rule:g}".ljust(23) + f" # {why}")
    return lines + ["  paste:"] + [f"    {p}" for p in paste], ok


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="tools/bounds.py", description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="scenarios (default: every run of the acceptance battery)")
    ap.add_argument("-j", "--jobs", type=int, default=default_jobs())
    ap.add_argument("--out", type=Path, default=REPO / "runs" / "bounds")
    args = ap.parse_args(argv)
    names = args.names or list(dict.fromkeys(r["scenario"] for r in load_battery(DEFAULT_BATTERY)))
    scenarios = [find_scenario(n) for n in names]
    plan = [(sc, s) for sc in scenarios for s in seeds_of(sc)]
    jobs = [(sc, RunOptions(seed=s, out=args.out / f"{sc.name}-{s}", quiet=True, golden=False))
            for sc, s in plan]
    flights = fly_all(jobs, args.jobs)
    all_ok = True
    for sc in scenarios:
        mine = [(s, f) for (other, s), f in zip(plan, flights, strict=True) if other is sc]
        lines, ok = report(sc, mine)
        all_ok &= ok
        print("\n".join(lines))
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""`hil golden update SCENARIO --why ...`: run the scenario in lockstep and accept it as the new
golden, with the reason kept in its HISTORY.md."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from harness.commands.run import NAV_HELP
from harness.errors import EXIT_FAIL, EXIT_PASS


def add_parser(sub: argparse._SubParsersAction) -> None:
    g = sub.add_parser("golden", help="golden trajectories")
    gsub = g.add_subparsers(dest="golden_command", required=True)
    gu = gsub.add_parser("update", help="regenerate a scenario's golden by running it")
    gu.add_argument("scenario")
    gu.add_argument("--why", required=True, help="why the golden changes (kept in HISTORY.md)")
    gu.add_argument("--nav", help=NAV_HELP)
    gu.set_defaults(fn=main)


def update_golden(scenario: str, why: str, nav: str | None = None) -> int:
    from harness import golden as goldens
    from harness.fixtures import find_scenario
    from harness.run import RunOptions, run_scenario
    from harness.versions import versions

    sc = find_scenario(scenario)
    with tempfile.TemporaryDirectory(prefix="hil-golden-") as tmp:
        result = run_scenario(sc, RunOptions(nav=nav, mode="lockstep", out=Path(tmp), golden=False, quiet=True))
        print(result.summary())
        if not result.passed:
            print(f"hil: {sc.name} did not pass; golden left unchanged", file=sys.stderr)
            return EXIT_FAIL
        goldens.update(result.out, goldens.golden_dir(sc.name), why, versions())
    print(f"golden updated: {goldens.golden_dir(sc.name)}")
    return EXIT_PASS


def main(args: argparse.Namespace) -> int:
    return update_golden(args.scenario, why=args.why, nav=args.nav)

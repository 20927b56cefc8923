"""`hil run SCENARIO`: fly one scenario and judge it."""

from __future__ import annotations

import argparse
from pathlib import Path

from harness.errors import EXIT_FAIL, EXIT_PASS

NAV_HELP = "navigator command template (default: the reference orthonav); see docs/CONTRACT.md"


def add_parser(sub: argparse._SubParsersAction) -> None:
    r = sub.add_parser("run", help="fly one scenario and judge it")
    r.add_argument("scenario", help="a scenario file, or the name of one in fixtures/scenarios")
    r.add_argument("--nav", help=NAV_HELP)
    r.add_argument("--mode", choices=["realtime", "accelerated", "lockstep"], help="timing mode (default: the scenario's)")
    r.add_argument("--speed", type=float, help="accelerated mode: simulated seconds per wall second")
    r.add_argument("--seed", type=int, help="override the scenario's seed")
    r.add_argument("--out", help="output directory (default: runs/<scenario>-<seed>)")
    r.add_argument("--gcs", help="also serve a ground station, e.g. udpout:127.0.0.1:14550")
    r.add_argument("--no-golden", action="store_true", help="skip the golden comparison")
    r.add_argument("--faketime", action="store_true",
                   help="run the navigator under libfaketime at the loop's speed (a navigator that reads the wall clock)")
    r.add_argument("--quiet", action="store_true", help="no progress line (the default under CI)")
    r.set_defaults(fn=main)


def main(args: argparse.Namespace) -> int:
    from harness.fixtures import find_scenario
    from harness.run import RunOptions, run_scenario

    scenario = find_scenario(args.scenario)
    opts = RunOptions(
        nav=args.nav, mode=args.mode, speed=args.speed, seed=args.seed,
        out=Path(args.out) if args.out else None, quiet=args.quiet, gcs=args.gcs,
        golden=not args.no_golden, faketime=args.faketime,
    )
    result = run_scenario(scenario, opts)
    print(result.summary())
    return EXIT_PASS if result.passed else EXIT_FAIL

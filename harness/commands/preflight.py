"""`hil preflight`: the acceptance battery (fixtures/preflight.toml), one table, one exit status."""

from __future__ import annotations

import argparse
from pathlib import Path

from harness.commands.run import NAV_HELP
from harness.errors import EXIT_FAIL, EXIT_PASS


def add_parser(sub: argparse._SubParsersAction) -> None:
    pf = sub.add_parser("preflight", help="the acceptance battery: every fixture scenario, one table")
    pf.add_argument("--nav", help=NAV_HELP)
    pf.add_argument("--battery", default=None, help="battery file (default fixtures/preflight.toml)")
    pf.add_argument("--out", help="output directory")
    pf.set_defaults(fn=main)


def main(args: argparse.Namespace) -> int:
    from harness.preflight import run_battery

    runs = run_battery(args.nav, Path(args.battery) if args.battery else None,
                       Path(args.out) if args.out else None)
    rows = []
    for r in runs:
        res = r.result
        failed = ", ".join(x.criterion for x in res.verdict.failures())
        rows.append((r.scenario, str(r.seed), "PASS" if res.passed else "FAIL",
                     f"{res.metrics.get('ate_rmse_m', float('inf')):.3f}", failed or "-", str(res.out)))
    head = ("scenario", "seed", "result", "ate_rmse_m", "failed criteria", "output")
    widths = [max(len(x[i]) for x in [head, *rows]) for i in range(len(head))]
    for row in [head, *rows]:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)))
    passed = all(r[2] == "PASS" for r in rows)
    print(f"preflight: {'PASS' if passed else 'FAIL'} ({sum(r[2] == 'PASS' for r in rows)}/{len(rows)})")
    return EXIT_PASS if passed else EXIT_FAIL

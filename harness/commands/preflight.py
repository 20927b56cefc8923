"""`hil preflight`: the acceptance battery (fixtures/preflight.toml), one table, one exit status."""

from __future__ import annotations

import argparse
from pathlib import Path

from harness.commands.run import NAV_HELP
from harness.errors import EXIT_FAIL, EXIT_PASS


def add_parser(sub: argparse._SubParsersAction) -> None:
    pf = sub.add_parser("preflight", help="the acceptance battery: every fixture and the fault catalogue, one table")
    pf.add_argument("--nav", help=NAV_HELP)
    pf.add_argument("--battery", default=None, help="battery file (default fixtures/preflight.toml)")
    pf.add_argument("--out", help="output directory")
    pf.add_argument("-j", "--jobs", type=int, default=None,
                    help="flights at once, each in its own process (default: the machine's cores)")
    pf.set_defaults(fn=main)


def main(args: argparse.Namespace) -> int:
    import time

    from harness.errors import UsageError
    from harness.pool import default_jobs
    from harness.preflight import run_battery

    jobs = args.jobs if args.jobs is not None else default_jobs()
    if jobs < 1:
        raise UsageError(f"-j {jobs}: expected at least 1")
    t0 = time.monotonic()
    runs = run_battery(args.nav, Path(args.battery) if args.battery else None,
                       Path(args.out) if args.out else None, workers=jobs)
    total = time.monotonic() - t0
    rows = []
    for r in runs:
        f = r.result
        failed = ", ".join(c for c, _ in f.failures)
        ate = f.metrics.get("ate_rmse_m", float("inf"))
        rows.append((r.scenario, str(r.seed), "PASS" if f.passed else "FAIL", f.safety or "-",
                     f"{ate:.3f}" if isinstance(ate, float) else str(ate), f"{f.wall_s:.1f}",
                     failed or "-", f.out))
    head = ("scenario", "seed", "result", "safety", "ate_rmse_m", "wall_s", "failed criteria", "output")
    widths = [max(len(x[i]) for x in [head, *rows]) for i in range(len(head))]
    for row in [head, *rows]:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)))
    passed = all(r[2] == "PASS" for r in rows)
    print(f"preflight: {'PASS' if passed else 'FAIL'} ({sum(r[2] == 'PASS' for r in rows)}/{len(rows)}) "
          f"in {total:.1f} s wall on {jobs} worker(s)")
    return EXIT_PASS if passed else EXIT_FAIL

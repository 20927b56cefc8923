"""`hil preflight`: the acceptance battery (fixtures/preflight.toml), one table, one exit status.

`--depth quick|full` adds the severity sweep (harness/sweep.py) at that depth after the battery,
with its per-kind table (largest size survived, sizes failed safe, sizes unsafe); an unsafe flight
in it fails the preflight as a failed battery run does."""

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
    pf.add_argument("--depth", choices=["battery", "quick", "full"], default="battery",
                    help="battery: the fixtures and the fault catalogue; quick or full: and the severity "
                         "sweep of every fault kind at that depth (see hil sweep)")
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
    unsafe = _sweep(args, jobs) if args.depth != "battery" else 0
    total = time.monotonic() - t0
    sweep = f", sweep {args.depth}: {unsafe} unsafe" if args.depth != "battery" else ""
    ok = passed and unsafe == 0
    print(f"preflight: {'PASS' if ok else 'FAIL'} ({sum(r[2] == 'PASS' for r in rows)}/{len(rows)}{sweep}) "
          f"in {total:.1f} s wall on {jobs} worker(s)")
    return EXIT_PASS if ok else EXIT_FAIL


def _sweep(args: argparse.Namespace, jobs: int) -> int:
    """The severity sweep of every kind at `args.depth`, its tables printed; how many flights
    in it were unsafe."""
    from harness.commands.sweep import print_table
    from harness.fixtures import REPO
    from harness.safety import UNSAFE
    from harness.sweep import SWEEPS, point_rows, run_sweep, summary_rows

    out = Path(args.out) / "sweep" if args.out else REPO / "runs" / "preflight-sweep"
    points = run_sweep(list(SWEEPS), args.depth, args.nav, out, jobs)
    print()
    print_table(("fault", "size", "base", "Hz", "outcome", "failed criteria", "wall_s"), point_rows(points))
    print()
    print_table(("fault", "size key", "largest survived", "failed safe", "unsafe"), summary_rows(points))
    return sum(p.outcome == UNSAFE for p in points)

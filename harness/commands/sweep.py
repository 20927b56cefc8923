"""`hil sweep [FAULT ...]`: fly fault kinds at graded physical sizes and say, per kind, the
largest size survived, the sizes failed safe and the sizes failed unsafely. Exit status 0 when
no flight was unsafe, 1 otherwise."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from harness.commands.run import NAV_HELP
from harness.errors import EXIT_FAIL, EXIT_PASS, UsageError


def add_parser(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser("sweep", help="fly fault kinds at graded sizes; survived / failed safe / unsafe per kind")
    s.add_argument("faults", nargs="*", help="fault kinds (default: every kind with a sweep)")
    s.add_argument("--depth", choices=["quick", "full"], default="quick",
                   help="quick: a few sizes in the corridor; full: every size, corridor and room, 10 and 40 Hz")
    s.add_argument("--nav", help=NAV_HELP)
    s.add_argument("--out", help="output directory (default: runs/sweep)")
    s.add_argument("-j", "--jobs", type=int, default=None, help="flights at once (default: the machine's cores)")
    s.set_defaults(fn=main)


def print_table(head: tuple[str, ...], rows: list[tuple[str, ...]]) -> None:
    widths = [max(len(x[i]) for x in [head, *rows]) for i in range(len(head))]
    for row in [head, *rows]:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)))


def main(args: argparse.Namespace) -> int:
    from harness.fixtures import REPO
    from harness.pool import default_jobs
    from harness.safety import UNSAFE
    from harness.sweep import SWEEPS, point_rows, run_sweep, summary_rows

    jobs = args.jobs if args.jobs is not None else default_jobs()
    if jobs < 1:
        raise UsageError(f"-j {jobs}: expected at least 1")
    kinds = args.faults or list(SWEEPS)
    t0 = time.monotonic()
    points = run_sweep(kinds, args.depth, args.nav, Path(args.out) if args.out else REPO / "runs" / "sweep", jobs)
    print_table(("fault", "size", "base", "Hz", "outcome", "failed criteria", "wall_s"), point_rows(points))
    print()
    print_table(("fault", "size key", "largest survived", "failed safe", "unsafe"), summary_rows(points))
    unsafe = sum(p.outcome == UNSAFE for p in points)
    print(f"sweep: {len(points)} flights, {unsafe} unsafe, in {time.monotonic() - t0:.1f} s wall on {jobs} worker(s)")
    return EXIT_FAIL if unsafe else EXIT_PASS

"""`hil fuzz --budget N --seed S`: fly N generated buildings and missions in lockstep on every
core, shrink the first failure to a smallest failing scenario, and keep failures in the example
database (OUT/examples) so the next run replays them first. Exit status 0 when nothing failed,
1 when a flight failed (unsafe, or any criterion without a fault), 2 for usage errors."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import TYPE_CHECKING

from harness.commands.run import NAV_HELP
from harness.errors import EXIT_FAIL, EXIT_PASS, UsageError

if TYPE_CHECKING:
    from harness.fuzz.search import Flown


def add_parser(sub: argparse._SubParsersAction) -> None:
    f = sub.add_parser("fuzz", help="fly generated buildings; shrink a failure to a scenario file",
                       description=__doc__)
    f.add_argument("--budget", type=int, default=20, help="generated flights to fly (default 20)")
    f.add_argument("--seed", type=int, default=0, help="the generator's seed (default 0)")
    f.add_argument("-j", "--jobs", type=int, default=None, help="flights at once (default: the machine's cores)")
    f.add_argument("--nav", help=NAV_HELP)
    f.add_argument("--out", help="output directory, holding the example database too (default: runs/fuzz)")
    f.add_argument("--shrink-flights", type=int, default=40,
                   help="flights the shrinker may spend on a failure (default 40)")
    f.add_argument("--no-faults", action="store_true", help="draw no fault into the flights")
    f.add_argument("--keep-runs", action="store_true",
                   help="keep the recordings of flights that did not fail (default: only the failures')")
    f.add_argument("--quiet", action="store_true", help="no line per flight as it lands")
    f.set_defaults(fn=main)


def _progress(f: Flown) -> None:
    import sys

    print(f"fuzz: {f.name} ({f.origin}): {'FAIL' if f.failed else 'ok'} {f.flight.safety} "
          f"in {f.flight.wall_s:.1f} s wall", file=sys.stderr, flush=True)


def main(args: argparse.Namespace) -> int:
    from harness.commands.sweep import print_table
    from harness.fixtures import REPO
    from harness.fuzz.search import FuzzRun, describe
    from harness.pool import default_jobs

    jobs = args.jobs if args.jobs is not None else default_jobs()
    for name, v, least in (("-j", jobs, 1), ("--budget", args.budget, 0), ("--shrink-flights", args.shrink_flights, 0)):
        if v < least:
            raise UsageError(f"{name} {v}: expected at least {least}")
    out = Path(args.out) if args.out else REPO / "runs" / "fuzz"
    t0 = time.monotonic()
    run = FuzzRun(out=out, seed=args.seed, budget=args.budget, workers=jobs, nav=args.nav,
                  shrink_flights=args.shrink_flights, faults=not args.no_faults,
                  keep_runs=args.keep_runs, on_flight=None if args.quiet else _progress)
    res = run.run()
    rows = []
    for f in res.flown:
        d, fl = f.draw, f.flight
        fault = dict(d.fault)
        rows.append((f.name, f.origin, str(d.rooms), f"{d.alpha_deg:g}", f"{40 / (d.skip + 1):g}",
                     str(len(d.mission.waypoints)), f"{d.mission.path_length_m(d.start):.1f}",
                     str(fault.get("kind", "-")), "FAIL" if f.failed else "ok", fl.safety or "-",
                     ", ".join(c for c, _ in fl.failures) or "-", f"{fl.wall_s:.1f}"))
    print_table(("flight", "origin", "rooms", "alpha", "Hz", "wps", "path_m", "fault", "result",
                 "safety", "failed criteria", "wall_s"), rows)
    print()
    # A draw hypothesis made twice is one flight: counted once.
    failures = list({f.name: f for f in res.flown if f.failed and f.origin != "shrinking"}.values())
    for f in res.still_failing:
        print(f"still failing from the database: {f.name}: {describe(f)}")
    if res.shrunk is not None and res.shrunk_from is not None:
        spent = " (shrink budget spent: maybe not the smallest)" if res.shrink_spent else ""
        print(f"shrunk {res.shrunk_from.name} in {res.shrink_flights} flight(s){spent} to {res.shrunk.name}: "
              f"{len(res.shrunk.draw.world.walls)} walls, {len(res.shrunk.draw.mission.waypoints)} waypoint(s), "
              f"{describe(res.shrunk)}")
    for p in res.written:
        print(f"  written: {p}  (replay: hil run {p})")
    unsafe = sum(f.flight.safety == "unsafe" for f in failures)
    distinct = {f.name: f for f in res.flown}.values()
    generated = sum(f.origin == "generated" for f in distinct)
    replayed = sum(f.origin == "replayed" for f in distinct)
    print(f"fuzz: {generated} generated and {replayed} replayed flight(s), {len(failures)} failed "
          f"({unsafe} unsafe), seed {args.seed}, in {time.monotonic() - t0:.1f} s wall on {jobs} worker(s); "
          f"example database {run.database_dir}")
    return EXIT_FAIL if failures or res.still_failing else EXIT_PASS

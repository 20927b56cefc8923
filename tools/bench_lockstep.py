"""Lockstep speed of the harness: fly a scenario (office_loop) N times with the reference
navigator and print wall seconds, simulated seconds and the speed factor (medians), then the
ray-casting cost of one 1081-beam scan against a 200-wall building.

`python tools/bench_lockstep.py [-n 3] [--scenario office_loop] [--nav PATH] [--no-pin]`

By default the process and the navigator it starts are pinned to one CPU (the first this process
may use), so the figure includes the navigator's own cost, as on a one-core machine. Wall time
is measured two ways: the whole run (`run_scenario`: set-up, flight, judge, report, PNG) and the
flight alone (the session's drive loop). Nothing here is a timed assertion: it prints figures.
The machine's load is printed with them (`os.getloadavg`), since a shared machine is noisy.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT))  # run as a script from the checkout

import numpy as np  # noqa: E402

from harness import session as session_mod  # noqa: E402
from harness.fixtures import DEFAULT_NAV, ORTHONAV, find_scenario  # noqa: E402
from harness.frames import MOUNT_H  # noqa: E402
from harness.raycast import ScannerView  # noqa: E402
from harness.run import RunOptions, run_scenario  # noqa: E402
from tests.world.test_raycast_bench import building_200_walls  # noqa: E402


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _child_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def fly(name: str, nav: str | None, out: Path) -> dict:
    """One lockstep run: whole-run and drive-loop wall, simulated time, CPU each side."""
    drive_wall: list[float] = []
    real_drive = session_mod.Session.drive

    def timed_drive(self, bench, quiet=True):  # noqa: ANN001, ANN202
        t0 = time.perf_counter()
        try:
            return real_drive(self, bench, quiet)
        finally:
            drive_wall.append(time.perf_counter() - t0)

    session_mod.Session.drive = timed_drive  # type: ignore[method-assign]
    try:
        cpu0, kids0, t0 = time.process_time(), _child_cpu(), time.perf_counter()
        res = run_scenario(find_scenario(name), RunOptions(mode="lockstep", nav=nav, out=out,
                                                           golden=False, quiet=True))
        wall = time.perf_counter() - t0
        cpu, kids = time.process_time() - cpu0, _child_cpu() - kids0
    finally:
        session_mod.Session.drive = real_drive  # type: ignore[method-assign]
    return {"sim": res.sim_s, "wall": wall, "drive": drive_wall[0] if drive_wall else float("nan"),
            "cpu": cpu, "nav_cpu": kids, "passed": res.passed}


def raycast_ms(runs: int = 200) -> tuple[float, float]:
    """(median, min) ms per 1081-beam scan, the scene of tests/world/test_raycast_bench.py."""
    world = building_200_walls()

    def pose_at(t: np.ndarray) -> np.ndarray:  # flying and turning through the sweep
        n = len(t)
        return np.column_stack([18.3 + 0.8 * t, 18.7 + 0.0 * t, np.full(n, 1.0),
                                np.full(n, 0.05), np.full(n, -0.03), 0.3 + 1.5 * t])

    view = ScannerView(world, MOUNT_H, pose_at)
    angles = np.radians(np.arange(1081) * 0.25 - 135.0)
    times = np.arange(1081) * (0.025 / 1440)
    for _ in range(20):
        view.cast(times, angles)
    dts = []
    for _ in range(runs):
        t0 = time.perf_counter()
        view.cast(times, angles)
        dts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(dts)), 1e3 * min(dts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", "--runs", type=int, default=3, help="flights (0: ray casting only)")
    ap.add_argument("--scenario", default="office_loop")
    ap.add_argument("--nav", help=f"navigator binary (default {ORTHONAV})")
    ap.add_argument("--no-pin", action="store_true", help="do not pin to one CPU")
    ap.add_argument("--no-raycast", action="store_true")
    args = ap.parse_args(argv)
    nav = None
    if args.nav:
        nav = DEFAULT_NAV.replace(str(ORTHONAV), str(Path(args.nav).resolve()), 1)
    pin = "not pinned"
    if not args.no_pin and hasattr(os, "sched_setaffinity"):
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})  # inherited by the navigator
        pin = f"pinned to CPU {cpu}"
    print(f"{args.scenario} in lockstep x{args.runs} ({pin}; load {_load()})", flush=True)
    rows = []
    with tempfile.TemporaryDirectory(prefix="hil-bench-lockstep-") as tmp:
        for i in range(args.runs):
            r = fly(args.scenario, nav, Path(tmp) / f"run{i}")
            rows.append(r)
            print(f"  run {i + 1}: {r['sim']:.1f} s simulated, {r['wall']:.2f} s wall "
                  f"({r['sim'] / r['wall']:.1f}x), flight {r['drive']:.2f} s "
                  f"({r['sim'] / r['drive']:.1f}x); CPU harness {r['cpu']:.2f} s, navigator "
                  f"{r['nav_cpu']:.2f} s; {'passed' if r['passed'] else 'FAILED'}", flush=True)
    if rows:
        sim = statistics.median(r["sim"] for r in rows)
        wall = statistics.median(r["wall"] for r in rows)
        drive = statistics.median(r["drive"] for r in rows)
        cpu = statistics.median(r["cpu"] for r in rows)
        nav_cpu = statistics.median(r["nav_cpu"] for r in rows)
        print(f"  median: {sim:.1f} s simulated, {wall:.2f} s wall, speed {sim / wall:.1f}x "
              f"(flight alone {drive:.2f} s, {sim / drive:.1f}x); CPU harness {cpu:.2f} s, "
              f"navigator {nav_cpu:.2f} s; load {_load()}", flush=True)
    if not args.no_raycast:
        med, best = raycast_ms()
        print(f"raycast: 1081 beams x 200 walls + 10 pillars: median {med:.3f} ms, "
              f"min {best:.3f} ms per scan", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

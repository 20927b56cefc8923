"""Lockstep speed of the harness: fly a scenario (office_loop) N times with the reference
navigator and print wall seconds, simulated seconds, CPU seconds and the speed factors
(medians), then the ray-casting cost of one 1081-beam scan against a 200-wall building.

`python tools/bench_lockstep.py [-n 3] [--scenario office_loop] [--nav PATH] [--no-pin]
[--workqueue-anywhere] [--baseline [COMMIT]]`

Every flight is a process of its own (this script run again with `-n 1 --child`), as `hil run`
and every flight of a battery is: its first flight pays what is imported lazily (matplotlib for
the picture), and the process's whole CPU (interpreter start-up and imports included) is
measured beside the run's own. With `--baseline` the same figures are measured for an earlier
commit too (default `BASELINE`, the harness before the lockstep work of issue 13's second
round), in the same run: its tree is exported with `git archive`, its compiled kernels built
there when it has them (`kernels/`, so both harnesses cast rays the same way), and its own copy
of this script flies the same scenario, with the same navigator binary, alternating with this
checkout's flights so both see the same machine.

By default the process and the navigator it starts are pinned to one CPU (the first this process
may use), so the figure includes the navigator's own cost, as on a one-core machine. A third
party carries every byte between them: the kernel's unbound workqueue worker that delivers a
pty's writes, which the kernel runs on whichever core is idle, the other one. So where permitted
(root) each flight is flown twice in a row, the second time with that work confined to the
same CPU (`emulators/ptyworkers.py`, `unbound_work_on`; the machine's mask is put back after),
and both figures are printed: the flight with all its work on one core, and the flight as the
machine runs it by default. Wall time
is measured two ways: the whole run (`run_scenario`: set-up, flight, judge, report, PNG) and the
flight alone (the session's drive loop). CPU three ways: the run's (`run_scenario`, in the
flight's process), the navigator's, and the flight's whole process (start-up and imports too,
less the navigator's). Nothing here is a timed assertion: it prints figures. The machine's load
is printed with them (`os.getloadavg`), since a shared machine is noisy.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from contextlib import nullcontext
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT))  # run as a script from the checkout

import numpy as np  # noqa: E402

from emulators import ptyworkers  # noqa: E402
from harness import session as session_mod  # noqa: E402
from harness.fixtures import DEFAULT_NAV, ORTHONAV, find_scenario  # noqa: E402
from harness.frames import MOUNT_H  # noqa: E402
from harness.raycast import ScannerView  # noqa: E402
from harness.run import RunOptions, run_scenario  # noqa: E402
from tests.world.test_raycast_bench import building_200_walls  # noqa: E402

# The harness before the second round of lockstep speed-ups (compiled ray casting and batched
# streams already in; docs/BENCHMARKS.md, lockstep section).
BASELINE = "74332bc6622215d6882c423e9fd379b4ec1dd1ab"
_RUN_LINE = re.compile(r"run \d+: ([\d.]+) s simulated, ([\d.]+) s wall .*flight ([\d.]+) s .*"
                       r"CPU harness ([\d.]+) s, navigator ([\d.]+) s; (passed|FAILED)")
_RAYCAST_LINE = re.compile(r"raycast: .* median ([\d.]+) ms, min ([\d.]+) ms")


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
            "cpu": cpu, "nav_cpu": kids, "passed": res.passed, "result": res}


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


def export_tree(commit: str, dest: Path) -> Path:
    """The repository's files at `commit` under `dest` (no .git), with its compiled kernels built
    when it has them (a crate without dependencies: seconds, offline)."""
    archive = subprocess.run(["git", "-C", str(REPO_ROOT), "archive", "--format=tar", commit],
                             check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    if (dest / "kernels" / "Cargo.toml").exists():
        subprocess.run(["cargo", "build", "--release", "--locked", "--quiet"], cwd=dest / "kernels",
                       check=True)
    return dest


def _tree_env(tree: Path) -> dict[str, str]:
    """A tree flies with its compiled kernels when it has them, numpy otherwise."""
    built = any((tree / "kernels" / "target" / "release").glob("libhil_kernels.*"))
    return {**os.environ, "HIL_KERNEL": "require" if built else "numpy"}


def fly_process(tree: Path, name: str, nav: str) -> dict:
    """One flight of `name` in a process of its own, by `tree`'s own bench script (its harness,
    our navigator binary): figures parsed from what it prints, and the process's whole CPU
    (everything it and its children used, less the navigator's figure)."""
    script = tree / "tools" / "bench_lockstep.py"
    argv = [sys.executable, str(script), "-n", "1", "--scenario", name, "--nav", nav,
            "--no-raycast", "--no-pin"]
    if "--child" in script.read_text():  # older scripts fly in their own process with -n 1
        argv.append("--child")
    kids0 = _child_cpu()
    out = subprocess.run(argv, cwd=tree, env=_tree_env(tree), capture_output=True, text=True,
                         check=True).stdout
    whole = _child_cpu() - kids0
    m = _RUN_LINE.search(out)
    if m is None:
        raise RuntimeError(f"bench of {tree} printed no run line:\n{out}")
    sim, wall, drive, cpu, nav_cpu = (float(x) for x in m.groups()[:5])
    return {"sim": sim, "wall": wall, "drive": drive, "cpu": cpu, "nav_cpu": nav_cpu,
            "process_cpu": whole - nav_cpu, "passed": m.group(6) == "passed"}


def baseline_raycast_ms(tree: Path) -> tuple[float, float]:
    out = subprocess.run([sys.executable, str(tree / "tools" / "bench_lockstep.py"), "-n", "0",
                          "--no-pin"], cwd=tree, env=_tree_env(tree),
                         capture_output=True, text=True, check=True).stdout
    m = _RAYCAST_LINE.search(out)
    if m is None:
        raise RuntimeError(f"baseline bench printed no ray-casting line:\n{out}")
    return float(m.group(1)), float(m.group(2))


def medians(rows: list[dict]) -> dict:
    """Median of each figure over flights; `speed` and `flight_speed` from the medians."""
    if not rows:
        return {}
    med = {k: statistics.median(r[k] for r in rows) for k in ("sim", "wall", "drive", "cpu",
                                                               "nav_cpu", "process_cpu")}
    med["speed"] = med["sim"] / med["wall"]
    med["flight_speed"] = med["sim"] / med["drive"]
    med["passed"] = all(r["passed"] for r in rows)
    return med


def compare(name: str, runs: int, nav: str | None, tree: Path | None, tmp: Path,
            report: bool = True, confine: tuple[int, ...] | None = None,
            ) -> tuple[dict, dict, dict, dict]:
    """Medians of `runs` flights of `name` by this checkout and (with `tree`) by the baseline,
    alternating: (now, baseline). With `confine` (a CPU), each flight is flown a second time
    with the kernel's unbound work confined to that CPU (ptyworkers.unbound_work_on), next to
    the first: (now, baseline, now confined, baseline confined); empty where not flown or not
    permitted."""
    nav_bin = str(ORTHONAV) if nav is None else nav.split()[0]
    rows: dict[tuple[str, bool], list[dict]] = {}
    sides = [("now", REPO_ROOT)] + ([("baseline", tree)] if tree is not None else [])
    for i in range(runs):
        for confined in (False, True) if confine is not None else (False,):
            with ptyworkers.unbound_work_on(set(confine or ())) if confined else nullcontext(True) as ok:
                if not ok:
                    continue
                for label, side in sides:
                    r = fly_process(side, name, nav_bin)
                    rows.setdefault((label, confined), []).append(r)
                    if report:
                        _print_run(label + (", kernel work confined" if confined else ""), i, r)
    return (medians(rows.get(("now", False), [])), medians(rows.get(("baseline", False), [])),
            medians(rows.get(("now", True), [])), medians(rows.get(("baseline", True), [])))


def _print_run(label: str, i: int, r: dict) -> None:
    print(f"  {label} run {i + 1}: {r['sim']:.1f} s simulated, {r['wall']:.2f} s wall "
          f"({r['sim'] / r['wall']:.1f}x), flight {r['drive']:.2f} s "
          f"({r['sim'] / r['drive']:.1f}x); CPU harness {r['cpu']:.2f} s, navigator "
          f"{r['nav_cpu']:.2f} s; {'passed' if r['passed'] else 'FAILED'}"
          + (f"; process {r['process_cpu']:.2f} s" if "process_cpu" in r else ""), flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", "--runs", type=int, default=3, help="flights (0: ray casting only)")
    ap.add_argument("--scenario", default="office_loop")
    ap.add_argument("--nav", help=f"navigator binary (default {ORTHONAV})")
    ap.add_argument("--no-pin", action="store_true", help="do not pin to one CPU")
    ap.add_argument("--no-raycast", action="store_true")
    ap.add_argument("--workqueue-anywhere", action="store_true",
                    help="do not also fly with the kernel's unbound work on the pinned CPU")
    ap.add_argument("--baseline", nargs="?", const=BASELINE, metavar="COMMIT",
                    help=f"measure COMMIT's harness beside this one (default {BASELINE[:8]})")
    ap.add_argument("--child", action="store_true",
                    help="fly in this process (what each flight's own process runs)")
    args = ap.parse_args(argv)
    nav = None
    if args.nav:
        nav = DEFAULT_NAV.replace(str(ORTHONAV), str(Path(args.nav).resolve()), 1)
    pin, cpu = "not pinned", None
    if not args.no_pin and hasattr(os, "sched_setaffinity"):
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})  # inherited by the navigator and the baseline's flights
        pin = f"pinned to CPU {cpu}"
    print(f"{args.scenario} in lockstep x{args.runs} ({pin}; load {_load()})", flush=True)
    with tempfile.TemporaryDirectory(prefix="hil-bench-lockstep-") as t:
        tmp = Path(t)
        if args.child:
            for i in range(args.runs):
                _print_run("now", i, fly(args.scenario, nav, tmp / f"{args.scenario}-{i}"))
            return 0
        tree = None
        if args.baseline:
            (tmp / "baseline").mkdir()
            tree = export_tree(args.baseline, tmp / "baseline")
        now, base, now_c, base_c = compare(args.scenario, args.runs, nav, tree, tmp,
                                           confine=None if cpu is None or args.workqueue_anywhere
                                           else (cpu,))
        base_label = f"baseline {args.baseline[:8]}" if tree else ""
        where = f"the kernel's unbound work on CPU {cpu} too"
        for label, med in (("now", now), (base_label, base), (f"now, {where}", now_c),
                           (f"{base_label}, {where}", base_c)):
            if med:
                print(f"  median {label}: {med['sim']:.1f} s simulated, {med['wall']:.2f} s wall, "
                      f"speed {med['speed']:.1f}x (flight alone {med['drive']:.2f} s, "
                      f"{med['flight_speed']:.1f}x); CPU harness {med['cpu']:.2f} s, navigator "
                      f"{med['nav_cpu']:.2f} s, {med['sim'] / (med['cpu'] + med['nav_cpu']):.1f}x "
                      f"simulated per CPU s; process {med['process_cpu']:.2f} s "
                      f"({med['sim'] / (med['process_cpu'] + med['nav_cpu']):.1f}x); "
                      f"load {_load()}", flush=True)
        if cpu is not None and not args.workqueue_anywhere and not now_c:
            print(f"  (the kernel's unbound work could not be confined: {ptyworkers.UNBOUND_CPUMASK} "
                  "is not writable here)", flush=True)
        if not args.no_raycast:
            med, best = raycast_ms()
            print(f"raycast: 1081 beams x 200 walls + 10 pillars: median {med:.3f} ms, "
                  f"min {best:.3f} ms per scan", flush=True)
            if tree is not None:
                med, best = baseline_raycast_ms(tree)
                print(f"raycast baseline: median {med:.3f} ms, min {best:.3f} ms per scan",
                      flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

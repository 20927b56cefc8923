"""`make mutants`: does the standard acceptance battery catch a broken navigator?

Each `*.patch` here is a realistic bug against `nav/` (made with `diff -u`, paths from the
repository root; its first line says what it breaks). For each, the navigator is copied afresh
to one scratch folder (every file newer than the last build), patched, built in the mutants'
one target directory (seeded once with the reference's compiled dependencies, never with
anything of the navigator's own crate) and its `cargo test` run. The binary is then proved to be the mutant: its hash must differ from the reference's and
from every other mutant's (a build that handed back a stale binary would otherwise score another
mutant's symptom). It then flies the battery of `hil preflight` (fixtures/preflight.toml) in the
battery's order, then the severity sweep at `hil preflight --depth quick`'s depth (every kind
with a sweep, harness/sweep.py), never a scenario picked for it. On a battery run a mutant is
caught only when a criterion that judges the flight against the truth fails (ATE, heading,
height, tracking, collision, landing, safety, the navigator's exit or answers), not a deviation
from the reference's golden: the battery must serve implementations whose goldens do not apply.
On a sweep flight, as in the preflight, only an unsafe flight counts (a fault may make the
mission fail). `cargo test` is reported beside it, and does not count as a catch.

A catch counts only on a run the reference navigator passes (it flies each run a mutant fails, once):
a run it fails would "catch" every mutant. By default a mutant's battery stops at its first catch (the runs already flying finish);
`--whole-battery` flies every run and counts how many caught it; `--depth battery` leaves the
sweep out.

`python tests/mutants/run.py [NAME ...] [-j N] [--whole-battery] [--no-cargo-test]` prints the score table (also
written to runs/mutants.md) and exits non-zero if any mutant survives.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from harness import interrupt  # noqa: E402
from harness.fixtures import DEFAULT_NAV, ORTHONAV, find_scenario  # noqa: E402
from harness.pool import Flight, default_jobs, fly, workers  # noqa: E402
from harness.preflight import DEFAULT_BATTERY, load_battery  # noqa: E402
from harness.run import RunOptions  # noqa: E402
from harness.safety import UNSAFE  # noqa: E402
from harness.scenario import Scenario  # noqa: E402
from harness.sweep import SWEEPS, plan  # noqa: E402

REFERENCE_BUILD = REPO / "nav" / "target" / "release"
# What of the reference's build a mutant's target directory starts from: the compiled
# dependencies (the crates.io ones take minutes to build), nothing of orthonav itself.
SEEDED = ("deps", "build", ".fingerprint")
OWN_CRATE = re.compile(r"orthonav|paper_mod")


@dataclass
class Score:
    name: str
    digest: str
    cargo_test: str
    caught: Flight | None
    failed: list[tuple[str, str]]
    flown: int
    catches: int
    total: int
    build_s: float
    battery_s: float
    void: list[str]  # runs the mutant failed that the reference fails too: no catch


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def seed_target(target: Path) -> None:
    """The reference's compiled dependencies into a fresh target directory."""
    if not REFERENCE_BUILD.is_dir():
        return  # a full build then

    def skip(folder: str, names: list[str]) -> list[str]:
        if Path(folder) == REFERENCE_BUILD:
            return [n for n in names if n not in SEEDED]
        return [n for n in names if OWN_CRATE.search(n)]

    shutil.copytree(REFERENCE_BUILD, target / "release", ignore=skip, symlinks=True)


def cargo(args: list[str], crate: Path, target: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "CARGO_TARGET_DIR": str(target)}
    return subprocess.run(["cargo", *args, "--release", "--locked"], cwd=crate, env=env,
                          capture_output=True, text=True)


def build(patch: Path, tmp: Path, tests: bool) -> tuple[Path, str]:
    """The mutant's binary, and what its `cargo test` said (unless `tests` is false).

    Every mutant builds from a fresh copy of nav/ at one path (`tmp/src/nav`) into one target
    directory (`tmp/target`): cargo compiles the dependencies once, and the build scripts'
    output paths stay valid (a target directory per mutant rebuilt them all, minutes each). The
    copy gives every file a new time, later than the previous mutant's build, so cargo rebuilds
    the crate itself: a copy that kept the files' times is how a stale binary came back before.
    The binary's hash is proved against the others' all the same (`score`)."""
    src, target = tmp / "src", tmp / "target"
    if (src / "nav").exists():
        shutil.rmtree(src / "nav")
    shutil.copytree(REPO / "nav", src / "nav", ignore=shutil.ignore_patterns("target"),
                    copy_function=shutil.copy)  # new times, not the repository's
    if not (src / "tests" / "vectors").exists():
        # The crate's tests read the SCIP exchange vectors from the repository.
        shutil.copytree(REPO / "tests" / "vectors", src / "tests" / "vectors")
    r = subprocess.run(["patch", "-p1", "-s", "-d", str(src), "-i", str(patch)], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{patch.name}: does not apply to nav/: {r.stdout}{r.stderr}")
    if not target.exists():
        seed_target(target)
    r = cargo(["build", "--bin", "orthonav"], src / "nav", target)
    if r.returncode != 0:
        raise SystemExit(f"{patch.name}: does not build:\n{r.stderr[-3000:]}")
    (tmp / patch.stem).mkdir()
    exe = tmp / patch.stem / "orthonav"
    shutil.copy2(target / "release" / "orthonav", exe)
    said = test_summary(cargo(["test", "--no-fail-fast"], src / "nav", target)) if tests else "not run"
    return exe, said


def test_summary(r: subprocess.CompletedProcess) -> str:
    """'pass', 'N failed (first names)' or why the tests did not build."""
    if r.returncode == 0:
        return "pass"
    failed = re.findall(r"^test (\S+) \.\.\. FAILED$", r.stdout, re.M)
    if not failed:
        return "tests do not build" if "error[" in r.stderr else f"exit {r.returncode}"
    return f"{len(failed)} failed ({', '.join(failed[:3])}{', ...' if len(failed) > 3 else ''})"


def truth_failures(failures: list[tuple[str, str]]) -> list[tuple[str, str]]:
    return [(c, d) for c, d in failures if not c.startswith("golden")]


def judged(f: Flight, sweep: bool) -> list[tuple[str, str]]:
    """What counts against a flight: its truth criteria on a battery run; on a sweep flight only
    its safety, as `hil preflight --depth quick` judges it."""
    if sweep:
        return [("safety", f.safety)] if f.safety == UNSAFE else []
    return truth_failures(f.failures)


def battery_jobs(nav: str, runs: list[dict], out: Path, depth: str) -> list[tuple[Scenario, RunOptions]]:
    """The battery's runs for navigator `nav`, as harness.preflight.run_battery makes them, then
    the sweep's flights at `depth` ("battery": none) as harness.sweep.run_sweep makes them."""
    jobs = []
    for r in runs:
        sc = find_scenario(r["scenario"])
        seed = r.get("seed", sc.seed)
        jobs.append((sc, RunOptions(nav=nav, seed=r.get("seed"), mode=r.get("mode"),
                                    out=out / f"{sc.name}-{seed}", quiet=True)))
    if depth != "battery":
        for *_, sc in plan(list(SWEEPS), depth):
            jobs.append((sc, RunOptions(nav=nav, out=out / "sweep" / sc.name, quiet=True, golden=False)))
    return jobs


class Reference:
    """The reference navigator's flights of the battery's runs, flown when a mutant first fails
    one: a catch counts only on a run the reference passes (a run it fails would "catch" every
    mutant)."""

    def __init__(self, runs: list[dict], out: Path, depth: str) -> None:
        self.jobs = battery_jobs(DEFAULT_NAV, runs, out, depth)
        self.sweep_from = len(runs)  # jobs from here on are the sweep's
        self.flights: dict[int, Flight] = {}

    def judged(self, i: int, f: Flight) -> list[tuple[str, str]]:
        return judged(f, i >= self.sweep_from)

    def passes(self, i: int) -> bool:
        return i in self.flights and not self.judged(i, self.flights[i])


def fly_battery(jobs: list[tuple[Scenario, RunOptions]], ref: Reference, n_workers: int,
                whole: bool) -> dict[int, Flight]:
    """The battery's runs in order, `n_workers` at a time, and the reference on each run the
    mutant fails; unless `whole`, no run is started once one has caught the mutant. The
    mutant's flights by their index in the battery."""
    done: dict[int, Flight] = {}
    todo = list(range(len(jobs)))

    def caught() -> bool:
        return any(ref.judged(i, f) and ref.passes(i) for i, f in done.items())

    with workers(n_workers) as pool:
        flying: dict[Future, tuple[bool, int]] = {}  # (the reference's?, run)
        while todo or flying:
            while todo and len(flying) < n_workers and (whole or not caught()):
                i = todo.pop(0)
                flying[pool.submit(fly, jobs[i])] = (False, i)
            if not flying:
                break
            finished, _ = wait(flying, return_when=FIRST_COMPLETED)
            for fut in finished:
                is_ref, i = flying.pop(fut)
                if is_ref:
                    ref.flights[i] = fut.result()
                    continue
                done[i] = fut.result()
                if ref.judged(i, done[i]) and i not in ref.flights:
                    flying[pool.submit(fly, ref.jobs[i])] = (True, i)
    return done


@dataclass
class Built:
    exe: Path
    cargo_test: str
    wall_s: float


def build_in(patch: Path, tmp: Path, tests: bool) -> Built:
    t0 = time.monotonic()
    exe, said = build(patch, tmp, tests)
    return Built(exe, said, time.monotonic() - t0)


def score(patch: Path, built: Built, hashes: dict[str, str], ref: Reference,
          args: argparse.Namespace) -> Score:
    t0 = time.monotonic()
    digest = sha256(built.exe)
    if digest in hashes:
        raise SystemExit(f"{patch.stem}: its binary is the same as {hashes[digest]}'s "
                         f"(sha256 {digest[:12]}): not the mutant")
    hashes[digest] = patch.stem
    template = DEFAULT_NAV.replace(str(ORTHONAV), str(built.exe), 1)
    jobs = battery_jobs(template, args.runs, built.exe.parent / "battery", args.depth)
    flights = fly_battery(jobs, ref, args.jobs, args.whole_battery)
    catches = [(i, ref.judged(i, f)) for i, f in sorted(flights.items()) if ref.passes(i)]
    catches = [(i, f) for i, f in catches if f]
    void = [Path(f.out).name for i, f in sorted(flights.items())
            if ref.judged(i, f) and not ref.passes(i)]
    first, failed = (flights[catches[0][0]], catches[0][1]) if catches else (None, [])
    return Score(patch.stem, digest, built.cargo_test, first, failed, len(flights), len(catches),
                 len(jobs), built.wall_s, time.monotonic() - t0, void)


def value(v: object) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def describe(s: Score) -> str:
    void = f" (not counted, the reference fails them too: {', '.join(s.void)})" if s.void else ""
    if s.caught is None:
        return f"survived all {s.total} runs{void}"
    what = ", ".join(f"{c}={value(s.caught.metrics[c])}" if c in s.caught.metrics else c
                     for c, _ in s.failed)
    return f"{Path(s.caught.out).name}: {what}; {s.catches} of {s.flown} runs flown caught it{void}"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="tests/mutants/run.py")
    ap.add_argument("names", nargs="*")
    ap.add_argument("-j", "--jobs", type=int, default=default_jobs())
    ap.add_argument("--battery", type=Path, default=DEFAULT_BATTERY,
                    help="battery file (default: the acceptance battery, fixtures/preflight.toml)")
    ap.add_argument("--whole-battery", action="store_true",
                    help="fly every run of the battery, not only until the first catch")
    ap.add_argument("--depth", choices=["battery", "quick"], default="quick",
                    help="the preflight depth flown: quick (the battery, then the quick sweep; the "
                         "default) or battery (the battery only)")
    ap.add_argument("--no-cargo-test", action="store_true",
                    help="skip the patched crate's tests (a quick look; make mutants runs them)")
    args = ap.parse_args(argv)
    interrupt.install()
    try:
        return score_all(args)
    except KeyboardInterrupt:
        print(f"mutants: interrupted by {interrupt.description()}: every build, flight and "
              "navigator ended", file=sys.stderr)
        return interrupt.exit_status()


def score_all(args: argparse.Namespace) -> int:
    # Read once: every mutant and the reference fly the same runs, whatever changes meanwhile.
    args.runs = load_battery(args.battery)
    patches = sorted(Path(__file__).parent.glob("*.patch"))
    if args.names:
        unknown = set(args.names) - {p.stem for p in patches}
        if unknown:
            print(f"no mutant named {sorted(unknown)[0]!r} in {Path(__file__).parent}", file=sys.stderr)
            return 2
        by_name = {p.stem: p for p in patches}
        patches = [by_name[n] for n in dict.fromkeys(args.names)]  # in the order given
    t0 = time.monotonic()
    rows: list[Score] = []
    hashes = {sha256(ORTHONAV): "the reference"}
    # The next mutants build, one at a time in a process of their own, while the current one
    # flies its battery. The builder is a process group of its own: cargo and rustc end with it
    # (and it with this process, however that ends).
    with (tempfile.TemporaryDirectory(prefix="hil-mutants-") as tmp,
          workers(1, "spawn", own_group=True) as builder):
        builds = [builder.submit(build_in, p, Path(tmp), not args.no_cargo_test) for p in patches]
        ref = Reference(args.runs, Path(tmp) / "reference", args.depth)
        for patch, built in zip(patches, builds, strict=True):
            s = score(patch, built.result(), hashes, ref, args)
            rows.append(s)
            print(f"{s.name}: {'CAUGHT' if s.caught else 'SURVIVED'} [{s.digest[:12]}] "
                  f"cargo test {s.cargo_test}; {describe(s)} (build {s.build_s:.0f} s, "
                  f"battery {s.battery_s:.0f} s)", flush=True)
    wall = time.monotonic() - t0
    n_caught = sum(r.caught is not None for r in rows)
    print(f"\nmutants caught by the standard battery: {n_caught}/{len(rows)} in {wall:.0f} s wall")
    report = ["| mutant | caught | binary sha256 | cargo test | caught by (first run in battery order: "
              "failed criteria) | build s | battery s |", "|---|---|---|---|---|---|---|"]
    report += [f"| {r.name} | {'yes' if r.caught else 'NO'} | {r.digest[:12]} | {r.cargo_test} | "
               f"{describe(r)} | {r.build_s:.0f} | {r.battery_s:.0f} |" for r in rows]
    out = REPO / "runs" / "mutants.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text("\n".join(report) + f"\n\nmutants caught: {n_caught}/{len(rows)} in {wall:.0f} s wall\n")
    print(f"table: {out}")
    return 0 if n_caught == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

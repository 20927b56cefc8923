"""The fuzz run: generated flights drawn by hypothesis, flown in lockstep on every core, the
first failure shrunk by hypothesis's own shrinker, and the failures kept in its example database.

Hypothesis draws one example at a time and shrinks one candidate at a time, so the run goes in
passes over one strategy, each replaying the same choices:

1. replay: the database's stored failures are drawn (read-only) and flown with the batch;
2. collect: `budget` flights drawn from the explicit seed (generation only, no database);
3. fly the whole batch at once on `workers` cores (`harness.pool`);
4. settle the database: its entries are run again against the batch's results, so those that
   pass now are dropped and those that still fail stay;
5. shrink: the generation is run again with the database writable and the shrink phase on. Up
   to the first failure every example is the batch's own (its result is looked up, not flown);
   each candidate the shrinker tries after it is flown, one at a time, until `shrink_flights` are
   spent (then the rest count as passing, which ends the shrink). The smallest failure found is
   written out and stored in the database.

A flight fails when it is unsafe (`harness.safety`) or, without a fault, when any criterion
fails. A flight with a fault may fail its mission and still be safe: that is no failure here.
"""

from __future__ import annotations

import shutil
import unittest
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as hyp_seed
from hypothesis.database import DirectoryBasedExampleDatabase, ExampleDatabase, ReadOnlyDatabase
from hypothesis.errors import HypothesisException

from harness.fuzz.draw import CLEARANCE_M, Draw
from harness.fuzz.strategy import flights, seeded_draws
from harness.pool import Flight, fly_all, summarize
from harness.run import RunOptions, run_scenario
from harness.safety import UNSAFE
from harness.scenario import Scenario


@dataclass
class Flown:
    """One flight of the run: its draw, the scenario file flown, and the result."""

    draw: Draw
    name: str
    path: Path
    flight: Flight
    origin: str  # replayed | generated | shrinking

    @property
    def failed(self) -> bool:
        return failed(self.draw, self.flight)


@dataclass
class FuzzResult:
    flown: list[Flown] = field(default_factory=list)
    shrunk: Flown | None = None  # the smallest failure the shrinker reached
    shrunk_from: Flown | None = None  # the batch's failure it started from
    shrink_flights: int = 0
    shrink_spent: bool = False  # the shrink ran out of flights before it ended
    still_failing: list[Flown] = field(default_factory=list)  # replayed from the database
    written: list[Path] = field(default_factory=list)  # the failures' scenario files


class FlightFailed(Exception):
    """The signal to hypothesis that a flight failed (it shrinks the draw that raised it)."""


def failed(d: Draw, f: Flight) -> bool:
    return f.safety == UNSAFE or (not d.fault and not f.passed)


@dataclass
class FuzzRun:
    """One `hil fuzz`: where it writes, what it flies, how hard it tries."""

    out: Path
    seed: int
    budget: int
    workers: int
    nav: str | None = None
    shrink_flights: int = 40
    clearance_m: float = CLEARANCE_M
    faults: bool = True
    keep_runs: bool = False  # keep the recordings of flights that did not fail
    on_flight: Callable[[Flown], None] | None = None
    cache: dict[str, Flown] = field(default_factory=dict)

    @property
    def database_dir(self) -> Path:
        return self.out / "examples"

    def database(self) -> ExampleDatabase:
        return DirectoryBasedExampleDatabase(str(self.database_dir))

    def _test(self, body: Callable[[Draw], None], db: ExampleDatabase | None,
              phases: tuple[Phase, ...], examples: int) -> Callable[[], None]:
        @settings(database=db, phases=phases, max_examples=max(examples, 1), deadline=None,
                  suppress_health_check=list(HealthCheck), report_multiple_bugs=False,
                  print_blob=False)
        @hyp_seed(self.seed)
        @given(flights(self.clearance_m, self.faults))
        def fuzz_flight(d: Draw) -> None:
            body(d)

        def in_seeded_draws() -> None:
            with seeded_draws():
                fuzz_flight()

        # One key for every pass and every run with the same strategy, so a failure stored by
        # one is replayed by the next (the key of `find` is set the same way).
        key = f"hil-fuzz/clearance={self.clearance_m:g}/faults={self.faults}".encode()
        fuzz_flight._hypothesis_internal_database_key = key  # type: ignore[attr-defined]
        return in_seeded_draws

    def _draws(self, db: ExampleDatabase | None, phases: tuple[Phase, ...], examples: int) -> list[Draw]:
        got: list[Draw] = []
        try:
            self._test(got.append, db, phases, examples)()
        except unittest.SkipTest:  # a replay with nothing stored
            pass
        return got

    def _file(self, d: Draw, origin: str) -> tuple[str, Path]:
        prov = (f"hil fuzz --seed {self.seed} ({origin}); the flight's own seed is `seed` below, "
                f"replay with `hil run`")
        name, _s, _w = d.texts(prov)
        return name, d.write(self.out / "scenarios", prov)

    def _job(self, sc: Scenario, name: str) -> tuple[Scenario, RunOptions]:
        return sc, RunOptions(nav=self.nav, out=self.out / "runs" / name, quiet=True, golden=False)

    def fly_batch(self, draws: list[tuple[Draw, str]]) -> list[Flown]:
        """Fly every draw not flown yet, `workers` at a time; the batch in its order."""
        todo: dict[str, tuple[Draw, str, Path]] = {}
        for d, origin in draws:
            name, path = self._file(d, origin)
            if name not in self.cache and name not in todo:
                todo[name] = (d, origin, path)
        names = list(todo)
        jobs = [self._job(load(todo[n][2]), n) for n in names]

        def done(i: int, f: Flight) -> None:
            d, origin, path = todo[names[i]]
            self._keep(Flown(d, names[i], path, f, origin))

        fly_all(jobs, self.workers, done)
        return [self.cache[self._file(d, o)[0]] for d, o in draws]

    def fly_one(self, d: Draw, origin: str) -> Flown:
        name, path = self._file(d, origin)
        if name not in self.cache:
            self._keep(Flown(d, name, path, summarize(run_scenario(*self._job(load(path), name))), origin))
        return self.cache[name]

    def _keep(self, f: Flown) -> None:
        self.cache[f.name] = f
        if not f.failed and not self.keep_runs:
            # Hundreds of recordings of flights that passed are worth less than the disk they
            # take; the scenario file stays and `hil run` flies it again.
            shutil.rmtree(self.out / "runs" / f.name, ignore_errors=True)
        if self.on_flight is not None:
            self.on_flight(f)

    def run(self) -> FuzzResult:
        res = FuzzResult()
        db = self.database()
        stored = self._draws(ReadOnlyDatabase(db), (Phase.reuse,), 1)
        generated = self._draws(None, (Phase.generate,), self.budget) if self.budget > 0 else []
        batch = self.fly_batch([(d, "replayed") for d in stored] + [(d, "generated") for d in generated])
        res.flown = list(batch)
        if stored:
            res.still_failing = self._settle(db)
        first = next((f for f in batch[len(stored):] if f.failed), None)
        if first is not None:
            res.shrunk_from = first
            self._shrink(db, res)
        for f in [*res.still_failing, *([res.shrunk] if res.shrunk else [])]:
            res.written.append(f.draw.write(self.out / "failures", _provenance(self.seed, f, res)))
        seen = {f.name for f in res.flown}
        res.flown += [f for n, f in self.cache.items() if n not in seen]  # flown while shrinking
        return res

    def _settle(self, db: ExampleDatabase) -> list[Flown]:
        """Replay the database against the batch's results: what passes now is dropped."""
        failing: list[Flown] = []

        def body(d: Draw) -> None:
            f = self.fly_one(d, "replayed")
            if f.failed:
                failing.append(f)
                raise FlightFailed(f.name)

        try:
            self._test(body, db, (Phase.reuse,), 1)()
        except (FlightFailed, HypothesisException, ExceptionGroup, unittest.SkipTest):
            pass
        return list({f.name: f for f in failing}.values())

    def _shrink(self, db: ExampleDatabase, res: FuzzResult) -> None:
        spent = 0
        failures: list[Flown] = []

        def body(d: Draw) -> None:
            nonlocal spent
            name, _p = self._file(d, "shrinking")
            if name not in self.cache:
                if spent >= self.shrink_flights:
                    res.shrink_spent = True
                    return  # out of flights: counted as passing, which ends the shrink
                spent += 1
            f = self.fly_one(d, "shrinking")
            if f.failed:
                failures.append(f)
                raise FlightFailed(f.name)

        try:
            self._test(body, db, (Phase.generate, Phase.shrink), self.budget)()
        except (FlightFailed, HypothesisException, ExceptionGroup):
            pass
        res.shrink_flights = spent
        # Hypothesis runs the smallest failure once more at the end: the last one raised.
        res.shrunk = failures[-1] if failures else None


def load(path: Path) -> Scenario:
    from harness.scenario import load_scenario

    return load_scenario(path)


def _provenance(seed: int, f: Flown, res: FuzzResult) -> str:
    if res.shrunk is f and res.shrunk_from is not None:
        return (f"hil fuzz --seed {seed}: shrunk from {res.shrunk_from.name} in {res.shrink_flights} "
                f"flight(s); fails: {describe(f)}")
    return f"hil fuzz --seed {seed}: stored in the example database, still fails: {describe(f)}"


def describe(f: Flown) -> str:
    crit = ", ".join(c for c, _ in f.flight.failures) or "-"
    return f"{f.flight.safety or '-'}; failed criteria: {crit}"

"""How `make mutants` counts a catch: the truth criteria on a battery run, only an unsafe flight
on a sweep flight (as `hil preflight --depth quick` judges it), never a golden deviation."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from harness.pool import Flight
from harness.safety import FAILED_SAFE, SURVIVED, UNSAFE

HERE = Path(__file__).parent


def _runner():  # noqa: ANN202 - the module object of tests/mutants/run.py
    spec = importlib.util.spec_from_file_location("mutants_run", HERE / "run.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["mutants_run"] = mod
    spec.loader.exec_module(mod)
    return mod


def _flight(safety: str, failures: list[tuple[str, str]]) -> Flight:
    return Flight("x", not failures, safety, failures, {}, "/tmp/x", "", 0.0, 0.0)


def test_a_battery_run_counts_truth_criteria_not_goldens() -> None:
    run = _runner()
    golden_only = _flight(SURVIVED, [("golden_truth_deviation_m", "0.06 > 0.05")])
    truth = _flight(SURVIVED, [("height_rmse_m", "0.051 > 0.021")])
    assert run.judged(golden_only, sweep=False) == []
    assert run.judged(truth, sweep=False) == [("height_rmse_m", "0.051 > 0.021")]


def test_a_sweep_flight_counts_only_when_unsafe() -> None:
    run = _runner()
    failed_safe = _flight(FAILED_SAFE, [("must_complete", "0/1")])
    unsafe = _flight(UNSAFE, [("no_collision", "west_end"), ("safety", "unsafe")])
    assert run.judged(failed_safe, sweep=True) == []
    assert run.judged(unsafe, sweep=True) == [("safety", UNSAFE)]


def test_the_sweep_follows_the_battery_in_the_jobs() -> None:
    run = _runner()
    runs = [{"scenario": "corridor"}]
    battery = run.battery_jobs("nav {x}", runs, Path("/tmp/m"), "battery")
    quick = run.battery_jobs("nav {x}", runs, Path("/tmp/m"), "quick")
    assert [sc.name for sc, _ in battery] == ["corridor"]
    assert quick[0][0].name == "corridor" and len(quick) > 10
    assert all(not opts.golden for _, opts in quick[1:])

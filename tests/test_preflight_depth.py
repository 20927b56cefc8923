"""`hil preflight --depth`: the severity sweep after the battery, its per-kind table, and an
unsafe sweep flight failing the preflight. The flights are stood in for (they are flown for real
by tests/e2e/test_battery.py and tests/e2e/test_sweep.py); what is tested is the command's part."""

from __future__ import annotations

from pathlib import Path

import pytest

from harness import preflight, sweep
from harness.cli import main
from harness.errors import EXIT_FAIL, EXIT_PASS
from harness.pool import Flight
from harness.preflight import BatteryRun
from harness.safety import FAILED_SAFE, SURVIVED, UNSAFE


def _flight(name: str, passed: bool, safety: str) -> Flight:
    return Flight(name, passed, safety, [] if passed else [("safety", "hit a wall")], {"ate_rmse_m": 0.01},
                  f"/tmp/{name}", "mission complete", 1.0, 40.0)


@pytest.fixture
def stand_ins(monkeypatch: pytest.MonkeyPatch) -> dict:
    seen: dict = {"outcome": SURVIVED}

    def battery(nav: str | None, battery: Path | None, out: Path | None, workers: int) -> list[BatteryRun]:
        seen["battery"] = workers
        return [BatteryRun("corridor", 1, _flight("corridor", True, SURVIVED))]

    def run_sweep(kinds: list[str], depth: str, nav: str | None, out: Path, workers: int) -> list[sweep.Point]:
        seen["sweep"] = (tuple(kinds), depth, workers)
        outcome = seen["outcome"]
        return [sweep.Point("stall", 2.0, "corridor", 40, _flight("s", outcome == SURVIVED, outcome))]

    monkeypatch.setattr(preflight, "run_battery", battery)
    monkeypatch.setattr(sweep, "run_sweep", run_sweep)
    return seen


def test_battery_depth_flies_no_sweep(stand_ins: dict, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["preflight", "-j", "1"]) == EXIT_PASS
    assert "sweep" not in stand_ins
    assert "largest survived" not in capsys.readouterr().out


@pytest.mark.parametrize("depth", ["quick", "full"])
def test_depth_sweeps_every_kind_and_prints_the_table(depth: str, stand_ins: dict,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["preflight", "--depth", depth, "-j", "2"]) == EXIT_PASS
    kinds, got_depth, workers = stand_ins["sweep"]
    assert set(kinds) == set(sweep.SWEEPS) and got_depth == depth and workers == 2
    out = capsys.readouterr().out
    assert "largest survived" in out and f"sweep {depth}: 0 unsafe" in out


def test_an_unsafe_sweep_flight_fails_the_preflight(stand_ins: dict, capsys: pytest.CaptureFixture[str]) -> None:
    stand_ins["outcome"] = UNSAFE
    assert main(["preflight", "--depth", "quick", "-j", "1"]) == EXIT_FAIL
    assert "1 unsafe" in capsys.readouterr().out


def test_failing_safe_in_the_sweep_does_not_fail_the_preflight(stand_ins: dict) -> None:
    stand_ins["outcome"] = FAILED_SAFE
    assert main(["preflight", "--depth", "quick", "-j", "1"]) == EXIT_PASS

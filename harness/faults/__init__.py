"""The fault catalogue (`catalogue`) and the schedule that fires a scenario's faults (`schedule`).
See docs/FAULTS.md."""

from __future__ import annotations

from harness.faults.catalogue import (
    CATALOGUE,
    FaultError,
    FaultKind,
    FaultTargets,
    ScannerTarget,
    validate,
)
from harness.faults.schedule import FaultSchedule
from harness.scenario import Scenario

__all__ = ["CATALOGUE", "FaultError", "FaultKind", "FaultSchedule", "FaultTargets", "ScannerTarget",
           "validate", "validate_all"]


def validate_all(sc: Scenario) -> None:
    """Every `[[faults]]` entry of `sc`, checked before anything starts (a FaultError names the
    first bad one)."""
    for i, entry in enumerate(sc.faults):
        validate(entry, f"{sc.path}: faults[{i}]")

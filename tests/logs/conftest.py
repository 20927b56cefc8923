"""Fixtures for the log tests: one simulated recording, written once per session in each format
(helpers in log_recordings.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from log_recordings import SimLog, simulate, write_bag, write_carmen, write_foxglove, write_mcap


@pytest.fixture(scope="session")
def sim() -> SimLog:
    return simulate()


@pytest.fixture(scope="session")
def recordings(sim: SimLog, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("logs")
    return {
        "bag": write_bag(sim, d / "room.bag"),
        "mcap": write_mcap(sim, d / "room.mcap", "cdr"),
        "mcap-ros1": write_mcap(sim, d / "room-ros1.mcap", "ros1"),
        "foxglove": write_foxglove(sim, d / "room-run.mcap"),
        "carmen": write_carmen(sim, d / "room.log"),
    }

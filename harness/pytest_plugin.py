"""pytest plugin: `--nav CMD` and a `hil_run` fixture, so a team's own CI can write
`assert hil_run("office_loop").passed`. Installed as the `hil` entry point (pytest11)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("hil", "hardware-in-the-loop harness")
    group.addoption("--nav", default=None, help="navigator command template for hil_run (default: orthonav)")
    group.addoption("--hil-mode", default=None, help="timing mode for hil_run (default: the scenario's)")


@pytest.fixture
def hil_run(request: pytest.FixtureRequest, tmp_path: Path) -> Callable[..., object]:
    """Run a scenario (a name in fixtures/scenarios or a path) and return its RunResult."""
    from harness.fixtures import find_scenario
    from harness.run import RunOptions, run_scenario

    def run(scenario: str, **overrides: object) -> object:
        opts = RunOptions(
            nav=request.config.getoption("--nav"),
            mode=request.config.getoption("--hil-mode"),
            out=tmp_path / Path(str(scenario)).stem,
            quiet=True,
        )
        for k, v in overrides.items():
            if not hasattr(opts, k):
                raise TypeError(f"hil_run: unknown option {k!r}")
            setattr(opts, k, v)
        return run_scenario(find_scenario(scenario), opts)

    return run

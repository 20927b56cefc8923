"""Where the project's own things are: the repository, the fixture scenarios, the reference
navigator and its default command template (docs/CONTRACT.md)."""

from __future__ import annotations

import shlex
from pathlib import Path

from harness.scenario import Scenario, load_scenario

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = REPO / "fixtures" / "scenarios"
ORTHONAV = REPO / "nav" / "target" / "release" / "orthonav"
DEFAULT_NAV = (
    f"{ORTHONAV} --lidar-h {{lidar_h}} --lidar-v {{lidar_v}} --mavlink {{mavlink}} "
    "--mission {mission} --alpha {alpha} --rate {rate} --trajectory-out {workdir}/orthonav.tum"
)
# The reference navigator when the harness flies and the navigator only localizes.
DEFAULT_NAV_LOCALIZE = DEFAULT_NAV + " --localize-only"


def default_nav(estimate_only: bool) -> str:
    """The reference navigator's command template for a flying or an estimate-only run."""
    return DEFAULT_NAV_LOCALIZE if estimate_only else DEFAULT_NAV


def navigator_template(given: str | None, estimate_only: bool) -> str:
    """The command template a run starts: the given one or the reference's. An estimate-only
    run gets the reference's `--localize-only` whether its template was given or not; any
    other navigator is told by `{estimate_only}` / HIL_ESTIMATE_ONLY (docs/CONTRACT.md)."""
    if given is None:
        return default_nav(estimate_only)
    words = shlex.split(given) if given.strip() else []
    reference = bool(words) and Path(words[0]).name == ORTHONAV.name
    if estimate_only and reference and "--localize-only" not in words:
        return given + " --localize-only"
    return given


def find_scenario(name_or_path: str | Path) -> Scenario:
    """A scenario file, or the name of one in fixtures/scenarios (fault scenarios as fault_NAME)."""
    p = Path(name_or_path)
    if not p.exists() and p.suffix == "":
        for cand in (SCENARIOS / f"{p.name}.toml",
                     SCENARIOS / "faults" / f"{p.name.removeprefix('fault_')}.toml"):
            if cand.exists():
                p = cand
                break
    return load_scenario(p)

"""The mutants `make mutants` flies stay flyable: each patch says what it breaks, still applies to
today's nav/, names no scenario to be judged by, and no two are the same bug."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).parent
REPO = HERE.parents[1]
PATCHES = sorted(HERE.glob("*.patch"))


def test_there_are_mutants_of_every_kind_asked_for() -> None:
    assert len(PATCHES) >= 15, [p.name for p in PATCHES]


@pytest.mark.parametrize("patch", PATCHES, ids=lambda p: p.stem)
def test_patch_says_what_it_breaks_and_applies(patch: Path) -> None:
    text = patch.read_text()
    first = text.splitlines()[0]
    assert first.startswith("# ") and len(first) > 30, f"{patch.name}: first line must say what it breaks"
    # A mutant is judged by the whole battery; no line may pick the scenario that catches it.
    assert not any(line.lstrip("# ").lower().startswith("catch") for line in text.splitlines()
                   if line.startswith("#")), patch.name
    touched = [line[6:] for line in text.splitlines() if line.startswith("+++ b/")]
    assert touched and all(t.startswith("nav/src/") for t in touched), touched
    r = subprocess.run(["patch", "-p1", "--dry-run", "-s", "-f", "-d", str(REPO), "-i", str(patch)],
                       capture_output=True, text=True)
    assert r.returncode == 0, f"{patch.name} no longer applies to nav/: {r.stdout}{r.stderr}"


def test_no_two_mutants_are_the_same_change() -> None:
    bodies = {}
    for p in PATCHES:
        body = "\n".join(line for line in p.read_text().splitlines()
                         if line[:1] in "+-" and not line.startswith(("+++", "---")))
        assert body not in bodies, f"{p.name} is the same change as {bodies.get(body)}"
        bodies[body] = p.name

"""Fly every scenario that has a golden in lockstep and check the run reproduces it bit for bit.

`python tools/check_goldens.py [NAME ...]` exits 0 when each run's truth.tum and estimate.tum are
byte-identical to `golden/NAME/` and its metrics equal the golden's, 1 otherwise, and prints one
line per scenario. A refactoring that must not change behaviour is checked with it; so is a
change that should, before `hil golden update` records the new behaviour with its reason.
"""

from __future__ import annotations

import hashlib
import json
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from harness.fixtures import find_scenario  # noqa: E402
from harness.golden import GOLDEN_ROOT  # noqa: E402
from harness.run import RunOptions, run_scenario  # noqa: E402

COMPARED_FILES = ("truth.tum", "estimate.tum")


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12]


def check(name: str, tmp: Path) -> tuple[bool, str]:
    gold = GOLDEN_ROOT / name
    res = run_scenario(find_scenario(name), RunOptions(mode="lockstep", out=tmp / name,
                                                       golden=False, quiet=True))
    problems = []
    for f in COMPARED_FILES:
        if (res.out / f).read_bytes() != (gold / f).read_bytes():
            problems.append(f"{f} {_digest(res.out / f)} != golden {_digest(gold / f)}")
    got = json.loads((res.out / "metrics.json").read_text())["metrics"]
    want = json.loads((gold / "metrics.json").read_text())["metrics"]
    keys = sorted(k for k in want if got.get(k) != want[k])
    if keys:
        problems.append("metrics differ: " + ", ".join(keys))
    return not problems, "; ".join(problems) or f"identical ({res.sim_s:.1f} s simulated)"


def main(argv: list[str]) -> int:
    names = argv or sorted(p.name for p in GOLDEN_ROOT.iterdir() if (p / "metrics.json").exists())
    ok_all = True
    with tempfile.TemporaryDirectory(prefix="hil-goldens-") as tmp:
        for name in names:
            ok, what = check(name, Path(tmp))
            ok_all &= ok
            print(f"{name:12s} {'OK  ' if ok else 'DIFF'} {what}", flush=True)
    return 0 if ok_all else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

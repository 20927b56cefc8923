"""`make mutants`: does the harness catch a broken navigator?

Each `*.patch` here is a realistic bug against `nav/` (made with `git diff`, paths from the
repository root). For each, the navigator is copied to a scratch folder, patched, built, and
flown through the scenarios its header names (`# catch: NAME NAME ...`); the mutant is caught when
at least one scenario fails, and the failed criteria name the symptom. Prints the score table
and exits non-zero if any mutant survives.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from harness.fixtures import DEFAULT_NAV, ORTHONAV, find_scenario  # noqa: E402
from harness.run import RunOptions, run_scenario  # noqa: E402


def scenarios_of(patch: Path) -> list[str]:
    for line in patch.read_text().splitlines():
        if line.startswith("# catch:"):
            return line.split(":", 1)[1].split()
    raise SystemExit(f"{patch}: no '# catch: SCENARIO ...' line")


def build(patch: Path, scratch: Path, target: Path) -> Path:
    shutil.copytree(REPO / "nav", scratch / "nav", ignore=shutil.ignore_patterns("target"))
    r = subprocess.run(["patch", "-p1", "-s", "-d", str(scratch), "-i", str(patch)], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{patch.name}: does not apply to nav/: {r.stdout}{r.stderr}")
    env = {**os.environ, "CARGO_TARGET_DIR": str(target)}
    r = subprocess.run(["cargo", "build", "--release", "--locked", "--bin", "orthonav"], cwd=scratch / "nav",
                       env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{patch.name}: does not build:\n{r.stderr[-3000:]}")
    exe = scratch / "orthonav"
    shutil.copy2(target / "release" / "orthonav", exe)
    return exe


def main() -> int:
    patches = sorted(Path(__file__).parent.glob("*.patch"))
    only = sys.argv[1:]
    if only:
        patches = [p for p in patches if p.stem in only]
    rows = []
    target = REPO / "nav" / "target" / "mutants"
    with tempfile.TemporaryDirectory(prefix="hil-mutants-") as tmp:
        for patch in patches:
            scratch = Path(tmp) / patch.stem
            scratch.mkdir()
            exe = build(patch, scratch, target)
            template = DEFAULT_NAV.replace(str(ORTHONAV), str(exe), 1)
            caught_by = []
            for name in scenarios_of(patch):
                sc = find_scenario(name)
                res = run_scenario(sc, RunOptions(nav=template, out=scratch / name, quiet=True, golden=False))
                if not res.passed:
                    symptoms = ", ".join(f"{x.criterion}={x.measured}" for x in res.verdict.failures())
                    caught_by.append(f"{name}: {symptoms}")
                    break  # one failing scenario is enough
            rows.append((patch.stem, bool(caught_by), caught_by[0] if caught_by else "survived every scenario"))
            print(f"{patch.stem}: {'CAUGHT' if caught_by else 'SURVIVED'}  {rows[-1][2]}", flush=True)
    caught = sum(r[1] for r in rows)
    print(f"\nmutants caught: {caught}/{len(rows)}")
    report = ["| mutant | caught | by (scenario: failed criteria) |", "|---|---|---|"]
    report += [f"| {n} | {'yes' if c else 'NO'} | {w} |" for n, c, w in rows]
    out = REPO / "runs" / "mutants.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text("\n".join(report) + f"\n\nmutants caught: {caught}/{len(rows)}\n")
    print(f"table: {out}")
    return 0 if caught == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())

"""`make mutants`: does the standard acceptance battery catch a broken navigator?

Each `*.patch` here is a realistic bug against `nav/` (made with `git diff`, paths from the
repository root; its first lines say what it breaks). For each, the navigator is copied to a
scratch folder, patched and built, and the binary is proved to be the mutant: its hash must
differ from the reference's and from every other mutant's (a build that hands back a stale
binary would otherwise score another mutant's symptom). It then flies the whole battery of
`hil preflight` (fixtures/preflight.toml), never a scenario picked for it. A mutant is caught
only when a criterion that judges the flight against the truth fails (ATE, heading, height,
tracking, collision, landing, safety, the navigator's exit or answers), not a deviation from the
reference's golden: the battery must serve implementations whose goldens do not apply.

`python tests/mutants/run.py [NAME ...] [-j N]` prints the score table (also written to
runs/mutants.md) and exits non-zero if any mutant survives.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from harness.fixtures import DEFAULT_NAV, ORTHONAV  # noqa: E402
from harness.pool import default_jobs  # noqa: E402
from harness.preflight import run_battery  # noqa: E402


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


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


def truth_failures(failures: list[tuple[str, str]]) -> list[tuple[str, str]]:
    return [(c, d) for c, d in failures if not c.startswith("golden")]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="tests/mutants/run.py")
    ap.add_argument("names", nargs="*")
    ap.add_argument("-j", "--jobs", type=int, default=default_jobs())
    args = ap.parse_args(argv)
    patches = sorted(Path(__file__).parent.glob("*.patch"))
    if args.names:
        patches = [p for p in patches if p.stem in args.names]
    rows = []
    hashes = {sha256(ORTHONAV): "the reference"}
    with tempfile.TemporaryDirectory(prefix="hil-mutants-") as tmp:
        for patch in patches:
            scratch = Path(tmp) / patch.stem
            scratch.mkdir()
            # A target directory per mutant: nothing of another build can be handed back.
            exe = build(patch, scratch, Path(tmp) / "target" / patch.stem)
            digest = sha256(exe)
            if digest in hashes:
                raise SystemExit(f"{patch.stem}: its binary is the same as {hashes[digest]}'s "
                                 f"(sha256 {digest[:12]}): not the mutant")
            hashes[digest] = patch.stem
            template = DEFAULT_NAV.replace(str(ORTHONAV), str(exe), 1)
            runs = run_battery(template, None, scratch / "battery", workers=args.jobs)
            caught = [(r, truth_failures(r.result.failures)) for r in runs]
            caught = [(r, f) for r, f in caught if f]
            if caught:
                r, f = caught[0]
                what = f"{r.scenario} (seed {r.seed}): " + ", ".join(
                    f"{c}={r.result.metrics.get(c, '')}" if c in r.result.metrics else c for c, _ in f)
                what += f"; {len(caught)} of {len(runs)} runs failed"
            else:
                what = f"survived all {len(runs)} runs"
            rows.append((patch.stem, bool(caught), digest[:12], what))
            print(f"{patch.stem}: {'CAUGHT' if caught else 'SURVIVED'} [{digest[:12]}]  {what}", flush=True)
    n_caught = sum(r[1] for r in rows)
    print(f"\nmutants caught by the standard battery: {n_caught}/{len(rows)}")
    report = ["| mutant | caught | binary sha256 | by (run: failed criteria) |", "|---|---|---|---|"]
    report += [f"| {n} | {'yes' if c else 'NO'} | {h} | {w} |" for n, c, h, w in rows]
    out = REPO / "runs" / "mutants.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text("\n".join(report) + f"\n\nmutants caught: {n_caught}/{len(rows)}\n")
    print(f"table: {out}")
    return 0 if n_caught == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""`make soak`: fly a short scenario many times in lockstep, mixing the ways a run can end
(normal ends, a navigator that crashes, Ctrl-C in the middle of a run, a navigator that stops
answering), then check that nothing built up: child processes, file descriptors, `hil-*`
temporary directories, the harness's memory, and that every recording reads back.

`python tools/soak.py [--runs 100] [--scenario PATH]` prints one line per run and a summary;
exit status 0 when nothing leaked and every recording was readable.
"""

from __future__ import annotations

import argparse
import gc
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from harness.fixtures import DEFAULT_NAV, find_scenario  # noqa: E402
from harness.record import read_run  # noqa: E402
from harness.run import RunOptions, run_scenario  # noqa: E402

HOP = REPO / "tests" / "e2e" / "data" / "hop.toml"
KINDS = ("normal", "crash", "interrupt", "silent")
# A navigator that streams the horizontal scanner and never answers (it stalls lockstep).
SILENT_NAV = (
    "import sys, serial\n"
    "s = serial.Serial(sys.argv[1], 115200, timeout=0.1)\n"
    "s.write(b'MD0000108001000\\n')\n"
    "while True:\n"
    "    s.read(4096)\n"
)


def rss_kib() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def children() -> list[int]:
    out = []
    for tid in os.listdir(f"/proc/{os.getpid()}/task"):
        out += [int(p) for p in Path(f"/proc/{os.getpid()}/task/{tid}/children").read_text().split()]
    return out


def hil_dirs(tmp: Path) -> list[str]:
    return sorted(p.name for p in tmp.glob("hil-*"))


def fly(kind: str, scenario: Path, out: Path, silent: Path) -> tuple[str, Path]:
    sc = find_scenario(scenario)
    if kind == "normal":
        res = run_scenario(sc, RunOptions(out=out, quiet=True, golden=False))
        return ("PASS" if res.passed else "FAIL") + f" ({res.end_reason})", res.files["mcap"]
    if kind == "crash":
        # The navigator is killed a moment after it starts: an exit the harness must judge.
        nav = f"sh -c 'exec timeout -s KILL 0.7 {DEFAULT_NAV}'"
        res = run_scenario(sc, RunOptions(nav=nav, out=out, quiet=True, golden=False))
        return f"{'PASS' if res.passed else 'FAIL'} ({res.end_reason})", res.files["mcap"]
    if kind == "silent":
        nav = f"{sys.executable} {silent} {{lidar_h}}"
        res = run_scenario(sc, RunOptions(nav=nav, out=out, quiet=True, golden=False, stall_timeout_s=0.3))
        return f"{'PASS' if res.passed else 'FAIL'} ({res.end_reason})", res.files["mcap"]
    # Ctrl-C in the middle of a run of the command, as a person at a terminal would.
    p = subprocess.Popen([sys.executable, "-m", "harness.cli", "run", str(scenario), "--out", str(out),
                          "--no-golden", "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         cwd=REPO, text=True)
    deadline = time.monotonic() + 60
    while not (out / "nav" / "nav.stderr").exists() and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.02)  # the navigator has been started
    time.sleep(0.2 + 0.1 * (len(str(out)) % 7))  # somewhere in the flight
    p.send_signal(signal.SIGINT)
    try:
        _, err = p.communicate(timeout=60)  # only a hang reaches this
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        return "HUNG: still running 60 s after SIGINT", out / "run.mcap"
    return f"exit {p.returncode} ({'interrupted' if p.returncode == 130 else 'ended first'})", out / "run.mcap"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="tools/soak.py", description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--scenario", default=str(HOP))
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="soak-"))
    os.environ["TMPDIR"] = str(tmp)
    tempfile.tempdir = str(tmp)
    try:
        return _soak(args, tmp)
    finally:
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)


def _soak(args: argparse.Namespace, tmp: Path) -> int:
    silent = tmp / "silent.py"
    silent.write_text(SILENT_NAV)
    # One run of each kind first, so what a first run loads once (imports, caches) is not
    # counted as growth.
    for kind in KINDS:
        fly(kind, Path(args.scenario), tmp / f"warm-{kind}", silent)
    gc.collect()
    before = {"rss_kib": rss_kib(), "fds": fds(), "children": len(children()), "dirs": len(hil_dirs(tmp))}
    unreadable, t0 = [], time.monotonic()
    log: list[str] = []
    counts = dict.fromkeys(KINDS, 0)
    for i in range(args.runs):
        kind = KINDS[i % len(KINDS)]
        counts[kind] += 1
        out = tmp / f"run{i:03d}"
        what, mcap = fly(kind, Path(args.scenario), out, silent)
        try:
            rec = read_run(mcap)
            ok = rec.verdict is not None and bool(rec.raw)
        except Exception as e:  # noqa: BLE001 - a recording that does not read back is the finding
            ok, what = False, f"{what}; recording unreadable: {e}"
        if not ok:
            unreadable.append(i)
        log.append(what)
        print(f"run {i:3d} {kind:9s} {what}{'' if ok else '  RECORDING NOT READABLE'}", flush=True)
    gc.collect()
    after = {"rss_kib": rss_kib(), "fds": fds(), "children": len(children()), "dirs": len(hil_dirs(tmp))}
    print(f"\n{args.runs} runs in {time.monotonic() - t0:.0f} s: "
          + ", ".join(f"{counts[k]} {k}" for k in KINDS))
    for key in before:
        print(f"  {key:9s} before {before[key]:8d}  after {after[key]:8d}")
    print(f"  recordings readable: {args.runs - len(unreadable)}/{args.runs}")
    leaked = (after["fds"] > before["fds"] or after["children"] > before["children"]
              or after["dirs"] > before["dirs"])
    grew = after["rss_kib"] - before["rss_kib"]
    # Memory: the allocator keeps some pages, so "flat" is a bound, not equality.
    flat = grew < 50 * 1024
    hung = sum("HUNG" in line for line in log)
    print(f"  memory growth {grew} KiB ({'flat' if flat else 'GROWING'}); hung after SIGINT: {hung}")
    return 0 if not leaked and flat and not unreadable and not hung else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

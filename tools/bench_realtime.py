"""The harness in real time: does a scan leave on its period, and how soon does the answer come?

Flies the hop scenario in `realtime` at 40 Hz, idle and with another process keeping one core
busy (`tools/load.py`), through the output paths (`PATHS`): `loop` (what came before: the loop
writes when it gets to each write), `emitter-normal` (the loop runs ahead and a thread writes each
port's bytes at their time, emulators/emitter.py, at normal priority), `emitter` (the default: the
emitter's thread in SCHED_FIFO where the machine permits it) and `emitter-allfifo` (the loop's
thread and the client too) and `tuned` (all that, and the kernel's pty workers raised). Each pair of (path, load) is two flights:

- reader side: `tools/rt_reader.py` is the navigator (an estimate-only flight, the harness
  flies); it stamps the read that completed each scan and each ATTITUDE: period jitter and the
  attitude rate as a client sees them;
- orthonav: the reference navigator flies; stamps taken as each write of a scan returned (the
  bytes are readable by then) and as each setpoint was read by the stub: scan-to-setpoint
  latency, and jitter on the write side.

During the reader-side flight a bare process sleeps to its own 25 ms deadlines
(`rt_reader.py --floor`): how late it wakes is what the machine allows anyone at that moment
(the machine is shared; its load average is printed too).

Every stamp is `time.monotonic_ns` (CLOCK_MONOTONIC, shared by the processes). Nothing here is
asserted: it prints, and with `--write` replaces its section of docs/BENCHMARKS.md.

    python tools/bench_realtime.py [--write] [--save rows.json]
        [--paths loop,emitter-normal,emitter,emitter-allfifo,tuned] [--loads idle,load]
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT))  # run as a script from the checkout
sys.path.insert(0, str(REPO_ROOT / "tools"))

import bench_doc  # noqa: E402
import numpy as np  # noqa: E402
from load import Load  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402
from rt_alone import PERIOD_MS, emitter_alone, jitter  # noqa: E402

from emulators.emitter import unpace  # noqa: E402
from harness.fixtures import DEFAULT_NAV, REPO, find_scenario  # noqa: E402
from harness.rig import Rig  # noqa: E402
from harness.run import RunOptions, run_scenario  # noqa: E402
from harness.scenario import Scenario  # noqa: E402

ATTITUDE_HZ = 100.0  # the stub's companion rate (emulators/pixhawk/streams.py)
READER = f"{sys.executable} {REPO / 'tools' / 'rt_reader.py'} --lidar-h {{lidar_h}} " \
         "--mavlink {mavlink} --out {workdir}/stamps.json"
NORMAL = {"HIL_EMITTER_PRIORITY": "normal", "HIL_LOOP_PRIORITY": "normal"}
# Each path: whether the emitter stays on, the scheduling the harness asks for
# (emulators/emitter.py), and whether the client (the reader, orthonav) reads in SCHED_FIFO 1.
PATHS = {
    "loop": ("loop", NORMAL, False),
    "emitter-normal": ("emitter", NORMAL, False),
    "emitter": ("emitter", {**NORMAL, "HIL_EMITTER_PRIORITY": "fifo"}, False),
    "emitter-allfifo": ("emitter", {"HIL_EMITTER_PRIORITY": "fifo", "HIL_LOOP_PRIORITY": "fifo"},
                        True),
    # A machine set up for real time: the kernel's pty workers raised too (emulators/ptyworkers.py).
    "tuned": ("emitter", {"HIL_EMITTER_PRIORITY": "fifo", "HIL_LOOP_PRIORITY": "fifo",
                          "HIL_PTY_WORKERS": "fifo"}, True),
}
LOADS = ("idle", "load")
# The figures docs/BENCHMARKS.md showed before the emitter (2026-12-13, loop path, idle, stamped
# in the scan hook rather than as the bytes left).
BEFORE = {"jitter_p50_ms": 0.91, "jitter_p99_ms": 6.62, "attitude_hz": 100.0,
          "latency_p50_ms": 1.20, "latency_p99_ms": 11.16}
SECTION = "## The harness in real time (hop scenario, 40 Hz)"


def hop() -> Scenario:
    return find_scenario(REPO / "tests" / "e2e" / "data" / "hop.toml")


class WriteProbe:
    """Stamps on the harness's side of an orthonav flight: each write of a horizontal scan as
    it returned, each ATTITUDE written, each setpoint read."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.scans: list[int] = []
        self.attitudes: list[int] = []
        self.setpoints: list[int] = []
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True

    def _written(self, key: object, data: bytes, t: int) -> None:
        if key is self._lidar and data.startswith(b"MD") and data[16:18] == b"99":
            self.scans.append(t)
        elif key is self._mav:
            for m in self._parser.parse_buffer(data) or []:
                if m.get_msgId() == mavlink.MAVLINK_MSG_ID_ATTITUDE:
                    self.attitudes.append(t)

    def attach(self, rig: Rig) -> None:
        self._lidar = rig.lidar_h.port
        self._mav = rig.stub.links[0].link.port
        self.priority = _detach_only(self.path)(rig)
        if self.path == "loop":
            # The loop path writes and then taps, in the loop's thread: stamp at the tap.
            for port in (self._lidar, self._mav):
                port.tap = _stamping(port.tap, lambda d, t, p=port: self._written(p, d, t))
        else:
            rig.emitter.on_written = self._written
        on_msg = rig.stub.on_companion_message

        def msg(m: mavlink.MAVLink_message, now: float) -> None:
            if m.get_msgId() == mavlink.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED:
                self.setpoints.append(time.monotonic_ns())
            on_msg(m, now)

        rig.stub.on_companion_message = msg


def _stamping(tap: Callable | None, stamp: Callable[[bytes, int], None]) -> Callable:
    def wrapped(direction: str, data: bytes, now: float) -> None:
        if direction == "tx":
            stamp(data, time.monotonic_ns())
        if tap is not None:
            tap(direction, data, now)
    return wrapped


def _rate_hz(stamps: list[int]) -> float:
    return (len(stamps) - 1) / ((stamps[-1] - stamps[0]) / 1e9) if len(stamps) > 1 else math.nan


def _latency(scans: list[int], setpoints: list[int]) -> dict:
    sp = np.asarray(setpoints, dtype=np.int64)
    lat = [(sp[i] - t) / 1e6 for t in scans if (i := np.searchsorted(sp, t)) < len(sp)]
    if not lat:
        return {"latency_p50_ms": math.nan, "latency_p99_ms": math.nan}
    return {"latency_p50_ms": float(np.median(lat)), "latency_p99_ms": float(np.percentile(lat, 99))}


def _detach_only(path: str) -> Callable[[Rig], str]:
    """The probe that takes the emitter off for the `loop` path; it says the emitter's
    scheduling (known once its thread runs)."""
    def attach(rig: Rig) -> str:
        if path == "loop":
            unpace(rig.loop, rig.paced_ports, rig.emitter)
            rig.emitter = None
            return "-"
        loop = "" if rig.emitter.loop_priority == "normal" else f", loop {rig.emitter.loop_priority}"
        workers = "" if not rig.emitter.pty_workers.workers else \
            f", {rig.emitter.pty_workers.describe()}"
        return (f"{rig.emitter.priority}{loop}{workers}"
                f"{'' if rig.emitter.native else ', Python writer'}")
    return attach


def _chrt_permitted() -> bool:
    try:
        return subprocess.run(["chrt", "-f", "1", "true"], capture_output=True).returncode == 0
    except OSError:
        return False


def _floor_p99(path: Path) -> float:
    late = np.asarray(json.loads(path.read_text())["late_ns"], dtype=np.int64) / 1e6
    return float(np.percentile(late, 99)) if len(late) else math.nan


def measure(path: str, load: str, tmp: Path) -> dict:
    """One (path, load) pair: the reader-side flight and the orthonav flight."""
    out = tmp / f"{path}-{load}"
    out.mkdir(parents=True)
    sc = hop()
    reader_sc = dataclasses.replace(sc, estimate_only=True)
    kind, env, client_fifo = PATHS[path]
    probe = WriteProbe(kind)
    os.environ.update(env)
    reader = READER + (" --fifo" if client_fifo else "")
    nav = f"chrt -f 1 {DEFAULT_NAV}" if client_fifo and _chrt_permitted() else None
    loadavg = os.getloadavg()[0]
    with Load(procs=1) if load == "load" else contextlib.nullcontext():
        floor = subprocess.Popen([sys.executable, str(REPO / "tools" / "rt_reader.py"), "--floor",
                                  "--out", str(out / "floor.json")])
        try:
            run_scenario(reader_sc, RunOptions(nav=reader, out=out / "reader", quiet=True,
                                               golden=False, mode="realtime",
                                               probe=_detach_only(kind)))
        finally:
            floor.terminate()
            floor.wait()
        res = run_scenario(sc, RunOptions(nav=nav, out=out / "orthonav", quiet=True, golden=False,
                                          mode="realtime", probe=probe.attach))
    for name in env:
        os.environ.pop(name)
    stamps = json.loads((out / "reader" / "nav" / "stamps.json").read_text())
    reader = jitter(stamps["scans"], PERIOD_MS)
    written = jitter(probe.scans, PERIOD_MS)
    att = _rate_hz(stamps["attitudes"])
    row = {
        "path": path, "load": load, "passed": res.passed,
        "priority": probe.priority + ("" if not client_fifo else
                                      f"; reader {stamps['priority']}, orthonav "
                                      f"{'SCHED_FIFO 1' if nav else 'normal'}"),
        "loadavg": loadavg, "floor_p99_ms": _floor_p99(out / "floor.json"),
        "scans": len(stamps["scans"]), **reader,
        "written_jitter_p99_ms": written["jitter_p99_ms"],
        "attitude_hz": att, "attitude_err_pct": abs(att - ATTITUDE_HZ) / ATTITUDE_HZ * 100,
        "attitude_written_hz": _rate_hz(probe.attitudes),
        **_latency(probe.scans, probe.setpoints),
    }
    print(f"  {path:7s} {load:4s}: jitter (reader) p50 {row['jitter_p50_ms']:.3f} p99 "
          f"{row['jitter_p99_ms']:.3f} max {row['jitter_max_ms']:.2f} ms, written p99 "
          f"{row['written_jitter_p99_ms']:.3f} ms, attitude {att:.2f} Hz, scan to setpoint p50 "
          f"{row['latency_p50_ms']:.2f} p99 {row['latency_p99_ms']:.2f} ms "
          f"({row['scans']} scans, orthonav {'passed' if res.passed else 'FAILED'}; emitter "
          f"{row['priority']}; load average {loadavg:.1f}, bare sleeper p99 "
          f"{row['floor_p99_ms']:.2f} ms)", flush=True)
    return row


def run_all(tmp: Path, paths: tuple[str, ...] = tuple(PATHS), loads: tuple[str, ...] = LOADS,
            ) -> tuple[list[dict], list[dict]]:
    """The flights, and the emitter alone (normal, fifo, and fifo with the pty workers raised)."""
    alone = [emitter_alone(pr, ld, tmp) for ld in loads for pr in ("normal", "fifo", "tuned")]
    return [measure(p, ld, tmp) for ld in loads for p in paths], alone


def section(results: tuple[list[dict], list[dict]], started: str) -> list[str]:
    """The markdown section of docs/BENCHMARKS.md."""
    rows, alone = results
    head = ("| path | load | scans | jitter p50 ms | jitter p99 ms | jitter max ms | written jitter p99 ms "
            "| attitude Hz | attitude error % | scan to setpoint p50 ms | scan to setpoint p99 ms "
            "| scheduling | load average | bare sleeper p99 ms |")
    out = [SECTION, "", f"Measured by `make bench` (`tools/bench_realtime.py`) on {started}.", "",
           head, "|" + "---|" * 14]
    for r in rows:
        out.append(f"| {r['path']} | {r['load']} | {r['scans']} | {r['jitter_p50_ms']:.3f} | "
                   f"{r['jitter_p99_ms']:.3f} | {r['jitter_max_ms']:.2f} | {r['written_jitter_p99_ms']:.3f} | "
                   f"{r['attitude_hz']:.2f} | {r['attitude_err_pct']:.2f} | {r['latency_p50_ms']:.2f} | "
                   f"{r['latency_p99_ms']:.2f} | {r['priority']} | {r['loadavg']:.1f} | "
                   f"{r['floor_p99_ms']:.2f} |")
    b = BEFORE
    out.append(f"| before (2026-12-13) | idle | 494 | {b['jitter_p50_ms']:.2f} | {b['jitter_p99_ms']:.2f} | "
               f"| | {b['attitude_hz']:.1f} | | {b['latency_p50_ms']:.2f} | {b['latency_p99_ms']:.2f} | | | |")
    out += ["", "The emitter alone (nothing else in its process; a 3.2 kB message every 25 ms handed over "
            "200 ms ahead, read on the pty's other end):", "",
            "| scheduling | load | messages | jitter p50 ms | jitter p99 ms | jitter max ms "
            "| written jitter p99 ms |", "|---|---|---|---|---|---|---|"]
    out += [f"| {a['priority']} | {a['load']} | {a['scans']} | {a['jitter_p50_ms']:.3f} | "
            f"{a['jitter_p99_ms']:.3f} | {a['jitter_max_ms']:.2f} | {a['written_jitter_p99_ms']:.3f} |"
            for a in alone]
    out += [
        "",
        "Targets at 40 Hz with another process keeping one core busy: jitter p99 <= 1 ms, attitude "
        "within 1 % of 100 Hz, scan to setpoint p99 <= 3 ms.",
        "",
        "- paths: `loop` is what came before: the loop writes as it gets to each write (the "
        "emitter taken off), every thread at normal priority. `emitter-normal`: the loop runs 15 "
        "ms ahead of the wall and the emitter's thread writes each port's bytes at their time (an "
        "absolute-deadline sleep, a 100 us spin and the writes in a C helper called without the "
        "interpreter lock, emulators/pace_write.c; the heap frozen out of GC), every thread at "
        "normal priority, as on a machine that permits nothing else (`HIL_EMITTER_PRIORITY=normal`). "
        "`emitter`: the default, the emitter's thread in SCHED_FIFO 3 where permitted (here the "
        "harness runs as root). `emitter-allfifo`: the loop's thread in SCHED_FIFO 1 too "
        "(`HIL_LOOP_PRIORITY=fifo`, only when asked: it then takes CPU from normal work, the "
        "navigator's included) and the client as well (the reader with `--fifo`, orthonav under "
        "`chrt -f 1`). `tuned`: a machine set up for real time, all of `emitter-allfifo` and the "
        "kernel's unbound workers, which carry every pty's bytes to its reader, in SCHED_FIFO 2 "
        "for the flight (`HIL_PTY_WORKERS=fifo`, emulators/ptyworkers.py; each put back as it "
        "was after).",
        "- jitter: |period - 25 ms| between consecutive scans, stamped by a client "
        "(`tools/rt_reader.py`) at the read that completed each scan message; written jitter: the "
        "same from stamps taken as each write of a scan returned, in the orthonav flight.",
        "- attitude: ATTITUDE messages per second at that client. Scan to setpoint: from the "
        "return of a scan's write to the stub's read of the next setpoint orthonav sent.",
        "- load: `tools/load.py` with one spinning process, at normal priority (not niced). The "
        "machine is shared with other work, so idle means no load of ours: the load average "
        "(1 min, at the start of the pair) and a bare process sleeping to its own 25 ms deadlines "
        "at the same time (`rt_reader.py --floor`, normal priority, how late it woke, p99) say "
        "what the machine allowed at the time.",
        "- before: the figures this file showed before the emitter, stamped in the scan hook (when "
        "the emulator thought it wrote), not as the bytes left.",
        "- reading them: written jitter is the harness's own (the emitter keeps its deadlines when "
        "the loop had the bytes ready, which needs the loop's share of a core: about 20 % of one "
        "for this flight). Reader-side jitter adds two hops the harness does not schedule: the "
        "kernel's worker that moves a pty's bytes to its reader, and the reader. Both run at "
        "normal priority unless the machine is set up otherwise, and with a core kept busy each "
        "may wait for a CPU for milliseconds: the emitter alone in SCHED_FIFO with a reader in "
        "SCHED_FIFO is still late by the worker's wait, and goes to a fraction of a millisecond "
        "once the worker is raised too (`tuned`).",
    ]
    return out


def write_section(lines: list[str], doc: Path = REPO / "docs" / "BENCHMARKS.md") -> None:
    """Replace this benchmark's section of `doc` (from its heading to the next one)."""
    bench_doc.replace_one(lines, doc)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="replace the section of docs/BENCHMARKS.md")
    ap.add_argument("--save", type=Path, help="write the measured rows here as JSON")
    ap.add_argument("--paths", default=",".join(PATHS))  # the dict's keys
    ap.add_argument("--loads", default=",".join(LOADS))
    args = ap.parse_args(argv)
    paths, loads = tuple(args.paths.split(",")), tuple(args.loads.split(","))
    bad = [p for p in paths if p not in PATHS] + [x for x in loads if x not in LOADS]
    if bad:
        print(f"bench_realtime: unknown {', '.join(bad)} (paths: {', '.join(PATHS)}; loads: "
              f"{', '.join(LOADS)})", file=sys.stderr)
        return 2
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    print(f"realtime at 40 Hz, {os.cpu_count()} cores ...", flush=True)
    with tempfile.TemporaryDirectory(prefix="hil-bench-rt-") as t:
        results = run_all(Path(t), paths, loads)
    if args.save is not None:
        args.save.write_text(json.dumps({"started": started, "results": results}, indent=1))
    lines = section(results, started)
    print("\n".join(lines))
    if args.write:
        write_section(lines)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

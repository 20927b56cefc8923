"""The emitter alone, for `tools/bench_realtime.py`: a scan-sized message every 25 ms written by
`emulators/emitter.py` to a pty whose other end `tools/rt_reader.py` reads, with nothing else in
the process. What the emitter keeps apart from the loop's work, and what the kernel's hand-over
to the reader adds (with the pty workers raised or not: emulators/ptyworkers.py)."""

from __future__ import annotations

import contextlib
import json
import math
import os
import subprocess
import sys
import time
import tty
from pathlib import Path

import numpy as np
from load import Load

from emulators import ptyworkers
from emulators.emitter import Emitter

REPO = Path(__file__).resolve().parent.parent
PERIOD_MS = 25.0  # 40 Hz
MD_ECHO = b"MD0000108000000\n"  # what rt_reader.py counts as a scan's first line


def jitter(stamps: list[int], nominal_ms: float) -> dict:
    p = np.diff(np.asarray(stamps, dtype=np.int64)) / 1e6
    if not len(p):
        return {"jitter_p50_ms": math.nan, "jitter_p99_ms": math.nan, "jitter_max_ms": math.nan}
    dev = np.abs(p - nominal_ms)
    return {"jitter_p50_ms": float(np.median(dev)), "jitter_p99_ms": float(np.percentile(dev, 99)),
            "jitter_max_ms": float(dev.max())}


def emitter_alone(priority: str, load: str, tmp: Path, seconds: float = 10.0) -> dict:
    """The emitter with nothing else to do: a scan-sized message every 25 ms, handed over 200 ms
    ahead of its time (so that this thread's own lateness does not count), written to a pty
    whose other end `rt_reader.py` reads (in SCHED_FIFO 1 unless `priority` is normal; "tuned"
    raises the kernel's pty workers too). What the emitter itself keeps, apart from the loop's
    work."""
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    out = tmp / f"alone-{priority}-{load}.json"
    msg = MD_ECHO + b"99b\n" + b"0" * 3200 + b"\n\n"
    os.environ["HIL_EMITTER_PRIORITY"] = "fifo" if priority == "tuned" else priority
    workers = ptyworkers.raise_workers("fifo" if priority == "tuned" else None)
    with contextlib.ExitStack() as undo:
        undo.callback(workers.restore)
        if load == "load":
            undo.enter_context(Load(procs=1))
        reader = subprocess.Popen([sys.executable, str(REPO / "tools" / "rt_reader.py"), "--lidar-h",
                                   os.ttyname(slave), "--out", str(out)]
                                  + (["--fifo"] if priority != "normal" else []))
        emitter = Emitter(lambda t: t).start()
        written: list[int] = []
        emitter.on_written = lambda key, data, t: written.append(t)
        try:
            time.sleep(0.5)  # the reader opens the pty
            t0 = time.monotonic() + 0.1
            count = int(seconds / 0.025)
            for k in range(count):
                due = t0 + k * 0.025
                time.sleep(max(0.0, due - 0.2 - time.monotonic()))
                emitter.submit("scan", master, msg, due)
            # Past the last one's time: `finish` would write what still waits at once.
            time.sleep(max(0.0, t0 + count * 0.025 - time.monotonic()))
        finally:
            got = emitter.priority + ("" if not workers.workers else f", {workers.describe()}")
            emitter.finish("scan")
            emitter.stop()
            reader.terminate()
            reader.wait()
            os.environ.pop("HIL_EMITTER_PRIORITY")
            os.close(master)
            os.close(slave)
    stamps = json.loads(out.read_text())
    row = {"priority": f"{got}; reader {stamps['priority']}", "load": load,
           "scans": len(stamps["scans"]), **jitter(stamps["scans"], PERIOD_MS),
           "written_jitter_p99_ms": jitter(written, PERIOD_MS)["jitter_p99_ms"]}
    print(f"  emitter alone, {priority:6s} {load:4s}: jitter (reader) p50 {row['jitter_p50_ms']:.3f} "
          f"p99 {row['jitter_p99_ms']:.3f} max {row['jitter_max_ms']:.2f} ms, written p99 "
          f"{row['written_jitter_p99_ms']:.3f} ms ({row['priority']}; load average "
          f"{os.getloadavg()[0]:.1f})", flush=True)
    return row


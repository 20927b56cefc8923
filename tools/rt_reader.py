"""The reader side of a realtime run, for `tools/bench_realtime.py`: a client that opens the
horizontal scanner and the autopilot link as a navigator would, starts the scan stream, and
stamps (`time.monotonic_ns`, the harness's wall clock) the read that completed each scan message
and the read that carried each ATTITUDE. It localizes nothing; run it in an estimate-only
scenario (the harness flies). On SIGTERM it writes the stamps as JSON to `--out` and exits.

With `--floor` it opens nothing: it sleeps to deadlines 25 ms apart, as a bare process with
nothing else to do, and writes how late it woke (ns) for each: what this machine's scheduler
allows anyone at that moment.

    python tools/rt_reader.py --lidar-h PATH --mavlink PATH --out stamps.json
    python tools/rt_reader.py --floor --out lateness.json
"""

from __future__ import annotations

import argparse
import json
import os
import select
import signal
import sys
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

MD_ALL = b"MD0000108000000\n"  # every step of a UTM-30LX, no cluster, no skip, unlimited


def _open(path: str) -> int:
    if path.startswith("serial:"):
        path = path[len("serial:"):].rsplit(":", 1)[0]
    return os.open(path, os.O_RDWR | os.O_NOCTTY)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lidar-h")
    ap.add_argument("--mavlink")
    ap.add_argument("--floor", action="store_true")
    ap.add_argument("--fifo", action="store_true",
                    help="read in SCHED_FIFO 1 where permitted (a prompt reader: the stamps then "
                         "say when the bytes came, not when this process was scheduled)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    stop: list[int] = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    priority = "normal"
    if args.fifo:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            priority = "SCHED_FIFO 1"
        except OSError:
            pass
    if args.floor:
        return floor(args.out, stop)
    if not args.lidar_h:
        ap.error("--lidar-h is needed (or --floor)")
    scans: list[int] = []
    attitudes: list[int] = []
    lidar = _open(args.lidar_h)
    mav = _open(args.mavlink) if args.mavlink else None  # without: the scanner alone
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    os.write(lidar, MD_ALL)
    buf = b""
    while not stop:
        try:
            ready, _, _ = select.select([fd for fd in (lidar, mav) if fd is not None], [], [], 0.5)
        except InterruptedError:
            continue
        for fd in ready:
            try:
                data = os.read(fd, 65536)
            except OSError:
                stop.append(1)  # the harness closed the device: the run is over
                break
            t = time.monotonic_ns()
            if fd == lidar:
                buf += data
                while (end := buf.find(b"\n\n")) >= 0:
                    msg, buf = buf[:end + 2], buf[end + 2:]
                    if msg.startswith(b"MD") and msg[16:18] == b"99":
                        scans.append(t)
            else:
                for m in parser.parse_buffer(data) or []:
                    if m.get_msgId() == mavlink.MAVLINK_MSG_ID_ATTITUDE:
                        attitudes.append(t)
    with open(args.out, "w") as f:
        json.dump({"scans": scans, "attitudes": attitudes, "priority": priority}, f)
    return 0


def floor(out: str, stop: list[int], period_ns: int = 25_000_000) -> int:
    late: list[int] = []
    t0 = time.monotonic_ns()
    k = 0
    while not stop:
        k += 1
        deadline = t0 + k * period_ns
        wait = (deadline - time.monotonic_ns()) / 1e9
        if wait > 0:
            time.sleep(wait)
        late.append(time.monotonic_ns() - deadline)
    with open(out, "w") as f:
        json.dump({"late_ns": late}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

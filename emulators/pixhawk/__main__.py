"""Run the stub on its own, in real time: `python -m emulators.pixhawk --companion-link PATH ...`.

Prints one JSON line with its links once they exist, runs until SIGTERM or SIGINT, then closes
the links (the pty symlink is removed) and exits 0.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from emulators.loop import EventLoop
from emulators.pixhawk.stub import PixhawkStub
from emulators.pixhawk.vehicle import Vehicle
from emulators.pty import PtyPort
from emulators.serve import serve


def _start(text: str) -> tuple[float, float, float, float]:
    parts = [float(v) for v in text.split(",")]
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"--start {text!r}: expected X,Y,Z,YAW_DEG")
    x, y, z, yaw_deg = parts
    return x, y, z, math.radians(yaw_deg)


def _param(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"--param {text!r}: expected NAME=VALUE")
    return name, float(value)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m emulators.pixhawk", description=__doc__)
    ap.add_argument("--companion-link", default=None,
                    help="stable symlink for the companion pty (or serial:PATH, udpin:HOST:PORT, tcp:HOST:PORT)")
    ap.add_argument("--gcs", default="udpout:127.0.0.1:14550",
                    help="ground-station link (udpout:HOST:PORT PX4-SITL style, or udpin:...)")
    ap.add_argument("--no-gcs", action="store_true", help="serve no ground-station link")
    ap.add_argument("--position-source", choices=("vision", "truth"), default="vision")
    ap.add_argument("--start", type=_start, default=(0.0, 0.0, 0.0, 0.0),
                    help="start pose X,Y,Z,YAW_DEG (world ENU)")
    ap.add_argument("--param", type=_param, action="append", default=[],
                    help="NAME=VALUE parameter override (repeatable)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    companion = args.companion_link
    if companion is not None and not companion.startswith(("serial:", "udp", "tcp:", "pty:", "/", ".")):
        companion = "./" + companion
    try:
        stub = PixhawkStub(Vehicle(args.start, seed=args.seed), companion=companion,
                           gcs=None if args.no_gcs else args.gcs,
                           position_source=args.position_source, params=dict(args.param),
                           seed=args.seed)
    except (ValueError, KeyError, OSError) as e:
        print(f"pixhawk stub: {e}", file=sys.stderr)
        return 2
    loop = EventLoop(mode="realtime")
    stub.attach(loop)

    def ready() -> None:
        print(json.dumps({"pixhawk": stub.describe(), "position_source": args.position_source}),
              flush=True)

    ptys = [p for lk in stub.links if isinstance(p := getattr(lk.link, "port", None), PtyPort)]
    serve(loop, [stub.close, loop.close], ready=ready, paced=ptys)
    return 0


if __name__ == "__main__":
    sys.exit(main())

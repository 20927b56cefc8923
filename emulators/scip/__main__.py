"""Standalone scanner: `python -m emulators.scip --model UTM-30LX --link /tmp/hil/ttyACM0`.

`--link` takes any transport (emulators/transports): a path or `pty:PATH` (a pty, the default),
`tcp:HOST:PORT` (SCIP over TCP as the Ethernet models speak it, loopback unless another address
is written out), `serial:DEVICE[:BAUD]` (an existing serial device: a USB-serial adapter, a USB
gadget port). Prints one JSON line (model, link, slave path, url) once the port is ready, serves in real time until
SIGTERM or SIGINT, then removes its link and exits 0. Point any SCIP driver at the link. It scans
the built-in 10 m x 8 m room; for a fixture's world, `hil devices --world FILE` serves both
scanners and the autopilot in that world.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence

from emulators.loop import EventLoop, SimClock
from emulators.pty import PtyPort
from emulators.scip.device import ScipDevice
from emulators.scip.models import MODELS
from emulators.scip.room import DefaultRoom
from emulators.serve import serve
from emulators.transports import TransportError, attach, parse_link

WORLD_ELSEWHERE = ("--world is not served by the standalone scanner (it knows only its built-in "
                   "room); `hil devices --world FILE` serves a fixture's world")


def _pose(text: str) -> tuple[float, float, float]:
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"pose {text!r}: expected X,Y,YAW_DEG") from None
    return x, y, math.radians(yaw)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m emulators.scip", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", choices=sorted(MODELS), default="UTM-30LX")
    p.add_argument("--link", required=True,
                   help="PATH (a pty's stable symlink), tcp:HOST:PORT or serial:DEVICE[:BAUD]")
    p.add_argument("--pose", type=_pose, default="4,4,0", help="X,Y,YAW_DEG in the room (m, deg)")
    p.add_argument("--instant", action="store_true", help="answer at once, not on scan cycles")
    p.add_argument("--seed", type=int, default=0, help="seed of the range noise")
    # Gone (it needed the harness's world model): a clear error rather than "unrecognized".
    p.add_argument("--world", "--height", dest="gone", help=argparse.SUPPRESS)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    p = _parser()
    args = p.parse_args(argv)
    if args.gone is not None:
        p.error(WORLD_ELSEWHERE)
    try:
        spec = parse_link(args.link)
    except TransportError as e:
        p.error(str(e))
    clock = SimClock()
    loop = EventLoop(clock, mode="realtime")
    dev = ScipDevice(
        args.model,
        clock,
        link=(spec.target or None) if spec.kind == "pty" else None,
        source=DefaultRoom(args.pose),
        seed=args.seed,
        instant=args.instant,
    )
    if spec.kind != "pty":
        try:
            attach(dev, args.link)
        except OSError as e:
            dev.close()
            p.error(f"--link {args.link}: {e}")
    loop.add(dev)

    def ready() -> None:
        line = {"model": args.model, "link": args.link, "slave": dev.port.slave_path}
        if spec.kind != "pty":
            line["url"] = dev.port.path
        print(json.dumps(line), flush=True)

    serve(loop, [dev.close, loop.close], ready=ready,
          paced=[dev.port] if isinstance(dev.port, PtyPort) else [])
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Standalone scanner: `python -m emulators.scip --model UTM-30LX --link /tmp/hil/ttyACM0`.

Prints one JSON line (model, link, slave path) once the pty is ready, serves in real time until
SIGTERM or SIGINT, then removes its link and exits 0. Point any SCIP driver at the link.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
from collections.abc import Sequence

from emulators.loop import EventLoop, SimClock
from emulators.scip.device import ScipDevice
from emulators.scip.models import MODELS
from emulators.scip.room import DefaultRoom, RangeSource


def _pose(text: str) -> tuple[float, float, float]:
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"pose {text!r}: expected X,Y,YAW_DEG") from None
    return x, y, math.radians(yaw)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m emulators.scip", description=__doc__)
    p.add_argument("--model", choices=sorted(MODELS), default="UTM-30LX")
    p.add_argument("--link", required=True, help="stable symlink to create for the pty slave")
    p.add_argument("--pose", type=_pose, default="4,4,0", help="X,Y,YAW_DEG in the room (m, deg)")
    p.add_argument("--height", type=float, default=1.0, help="vehicle height with --world (m)")
    p.add_argument("--instant", action="store_true", help="answer at once, not on scan cycles")
    p.add_argument("--seed", type=int, default=0, help="seed of the range noise")
    p.add_argument("--world", help="a floor-plan file (harness world format) instead of the room")
    return p


def _source(args: argparse.Namespace) -> RangeSource:
    if not args.world:
        return DefaultRoom(args.pose)
    # Imported only here: the emulator runs without the harness installed.
    from harness.frames import MOUNT_H
    from harness.raycast import ScannerView
    from harness.world import load_world

    x, y, yaw = args.pose
    return ScannerView.fixed(load_world(args.world), MOUNT_H, (x, y, args.height, 0.0, 0.0, yaw))


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    clock = SimClock()
    loop = EventLoop(clock, mode="realtime")
    dev = ScipDevice(
        args.model,
        clock,
        link=args.link,
        source=_source(args),
        seed=args.seed,
        instant=args.instant,
    )
    loop.add(dev)
    stop = False

    def on_signal(signum: int, frame: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    print(json.dumps({"model": args.model, "link": args.link, "slave": dev.port.slave_path}))
    sys.stdout.flush()
    try:
        loop.run(stop=lambda: stop)
    finally:
        dev.close()
        loop.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())

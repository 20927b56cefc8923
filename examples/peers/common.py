"""What both peers share: the command line, scan points, the map frame, and the run loop.

A peer is a `Matcher` (scan points in, pose of the scanner in the frame of its first scan out)
plugged into `run_peer`, which owns the devices and the lockstep rules of CONTRACT.md: time comes
only from scan timestamps; when a scan is complete the MAVLink input is drained first; the answer
to a scan goes out in one write. The map frame (CONTRACT.md) has its origin at the start and its x
axis along the wall direction nearest to the initial heading: the dominant wall direction of the
first scan, taken modulo alpha (`scan_geometry.wall_direction`), rotates the matcher's frame into
it.
"""

from __future__ import annotations

import argparse
import math
import select
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import numpy as np

from examples.peers.mavlink_out import LinkError, MavlinkOut, serial_path
from examples.peers.scan_geometry import (
    Deskew,
    floor_height,
    rotation_between,
    scan_points,
    valid_returns,
    wall_direction,
)
from examples.peers.scip_client import ScipClient, ScipError


class Matcher(Protocol):
    """A scan matcher: points (N, 2) in the scanner frame -> pose (x, y, yaw) in its own frame,
    the scanner's pose at the first scan being the origin."""

    name: str

    def register(self, points: np.ndarray, turn_hint: float | None) -> tuple[float, float, float]:
        """`turn_hint`: a coarse yaw since the last scan (rad) from `rotation_between`."""
        ...


class UsageError(ValueError):
    """A bad command-line argument (exit 2 with one line)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def parse_args(prog: str, argv: Sequence[str] | None) -> argparse.Namespace:
    """The contract's command line (the mission is accepted and unused: estimate only)."""
    p = _Parser(prog=prog, description="estimate-only scan-matching navigator (peer)")
    p.add_argument("--lidar-h", required=True, help="horizontal UTM-30LX serial device")
    p.add_argument("--lidar-v", help="vertical URG-04LX: the height above the floor (else 0)")
    p.add_argument("--mavlink", required=True, help="serial:PATH:BAUD of the autopilot")
    p.add_argument("--alpha", type=float, default=90.0, help="wall grid angle, degrees")
    p.add_argument("--mission", help="mission TOML (ignored: this peer only localizes)")
    p.add_argument("--rate", type=float, default=40.0,
                   help="horizontal scan rate in Hz: 40, or 40 / (skip + 1) with MD skip")
    p.add_argument("--localize-only", action="store_true",
                   help="accepted for the harness template; this peer always only localizes")
    p.add_argument("--no-deskew", action="store_true",
                   help="do not compensate the turn during a sweep")
    p.add_argument("--trajectory-out", help="write the map-frame trajectory here (TUM format)")
    p.add_argument("--workdir", help="accepted for the harness template; unused")
    a = p.parse_args(argv)
    if not (0.0 < a.alpha <= 180.0) or not math.isfinite(a.alpha):
        raise UsageError(f"--alpha {a.alpha:g}: expected degrees in (0, 180]")
    if not (a.rate > 0 and math.isfinite(a.rate)):
        raise UsageError(f"--rate {a.rate:g}: expected a positive rate in Hz")
    try:
        serial_path(a.mavlink)
    except LinkError as e:
        raise UsageError(str(e)) from None
    if a.mission is not None and not Path(a.mission).is_file():
        raise UsageError(f"--mission {a.mission}: no such file")
    return a


class PerScanCost:
    """Matcher time per scan (wall time measured around the matcher only: not an output)."""

    def __init__(self) -> None:
        self.ms: list[float] = []
        self.dropped = 0  # scans the parser dropped (bad sum, torn, wrong length)

    def summary(self, name: str) -> str:
        """One line: scans processed, the matcher's median and p99 per scan, scans dropped."""
        if not self.ms:
            return f"{name}: 0 scans, dropped {self.dropped}"
        a = np.asarray(self.ms)
        return (f"{name}: {len(a)} scans, matcher median {np.median(a):.2f} ms, "
                f"p99 {np.percentile(a, 99):.2f} ms per scan, dropped {self.dropped}")


class _Stop(Exception):
    pass


def _raise_stop(signum: int, frame: object) -> None:
    # Once: a second signal while shutting down must not interrupt the summary.
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise _Stop


def run_peer(matcher: Matcher, args: argparse.Namespace) -> int:
    """Set the devices up, then answer every complete scan until SIGTERM/SIGINT."""
    cost = PerScanCost()
    signal.signal(signal.SIGTERM, _raise_stop)
    signal.signal(signal.SIGINT, _raise_stop)
    link = scanner = vertical = traj = None
    try:
        if args.trajectory_out:
            traj = open(args.trajectory_out, "w")  # noqa: SIM115 - closed in finally
        link = MavlinkOut(args.mavlink)  # the autopilot link first: the harness waits for it
        scanner = ScipClient(args.lidar_h)
        g = scanner.start(args.rate)
        angles = g.angles(g.amin, g.amax)
        height = 0.0
        if args.lidar_v:
            vertical = ScipClient(args.lidar_v)
            gv = vertical.start(switch_scip20=True)
            angles_v = gv.angles(gv.amin, gv.amax)
        heading: float | None = None  # matcher frame -> map frame rotation
        prev_mm: np.ndarray | None = None
        deskew = None if args.no_deskew else Deskew(g, np.arange(g.amin, g.amax + 1))
        while True:
            select.select([scanner.fileno()], [], [], 1.0)
            for scan in scanner.read_available():
                link.drain()  # everything older than the scan, taken in before answering
                if vertical is not None:
                    for vscan in vertical.read_available(drain=True):
                        h = floor_height(vscan.ranges_mm, angles_v, gv)
                        height = height if h is None else max(h, 0.0)
                pts = scan_points(scan.ranges_mm, angles, g)
                if heading is None:
                    heading = wall_direction(pts, args.alpha)
                if deskew is not None:
                    pts = deskew.apply(pts, deskew.beam_dt[valid_returns(scan.ranges_mm, g)])
                hint = None if prev_mm is None else rotation_between(prev_mm, scan.ranges_mm, g)
                prev_mm = scan.ranges_mm
                t0 = time.perf_counter()
                x, y, yaw = matcher.register(pts, hint)
                cost.ms.append((time.perf_counter() - t0) * 1e3)
                if deskew is not None:
                    deskew.update(scan.stamp_ms, yaw)
                c, s = math.cos(heading), math.sin(heading)
                mx, my = c * x + s * y, -s * x + c * y
                myaw = math.atan2(math.sin(yaw - heading), math.cos(yaw - heading))
                if traj is not None:  # before the answer: a stop right after it keeps the line
                    traj.write(f"{scan.stamp_ms / 1000:.3f} {mx:.4f} {my:.4f} {height:.4f} 0 0 "
                               f"{math.sin(myaw / 2):.6f} {math.cos(myaw / 2):.6f}\n")
                link.answer(scan.stamp_ms, mx, my, height, myaw)
    except _Stop:
        status = 0
    except (ScipError, OSError) as e:
        print(f"{matcher.name}: {e}", file=sys.stderr)
        status = 1
    finally:
        if scanner is not None and scanner.parser is not None:
            cost.dropped = scanner.parser.dropped
        if traj is not None:
            traj.close()
        for client in (scanner, vertical):
            if client is not None:
                client.stop()
        if link is not None:
            link.close()
    print(cost.summary(matcher.name), file=sys.stderr)
    return status


def main_for(prog: str, make: type, argv: Sequence[str] | None = None) -> int:
    """Parse the arguments (exit 2 on a bad one), build the matcher, run."""
    try:
        args = parse_args(prog, argv)
    except UsageError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    return run_peer(make(), args)

"""`hil replay-log LOG`: feed a recording of real scans (ROS 1 bag, MCAP, CARMEN, also .gz or .bz2)
to a localize-only navigator and score it against the log's reference poses. Exit status 0 pass,
1 fail, 2 bad input, 3 unscored (the log has no reference poses; the map quality is reported)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from harness.commands.run import NAV_HELP
from harness.errors import EXIT_FAIL, EXIT_PASS, EXIT_USAGE, UsageError

# Ran to the end of the log, but with nothing to score against: never a PASS.
EXIT_UNSCORED = 3
EXIT_HELP = ("exit status: 0 PASS (ATE RMSE under --max-ate), 1 FAIL, 2 bad input or argument, "
             "3 UNSCORED (the log has no reference poses: the report gives the map's quality "
             "instead, never a PASS)")


def add_parser(sub: argparse._SubParsersAction) -> None:
    rl = sub.add_parser("replay-log", help="feed a recording of real scans (ROS 1 bag, MCAP, CARMEN) to a navigator and score it",
                        epilog=EXIT_HELP)
    rl.add_argument("log", help="a .bag, .mcap or CARMEN .log/.clf, optionally .gz or .bz2")
    rl.add_argument("--nav", help=NAV_HELP)
    rl.add_argument("--out", help="output directory")
    rl.add_argument("--topic", help="the LaserScan topic (bags and MCAP; default: the first one), or for CARMEN the line keyword (FLASER, ROBOTLASER1, ...)")
    rl.add_argument("--max-ate", type=float, default=0.5, help="ATE RMSE bound in metres when the log has reference poses (> 0)")
    rl.add_argument("--alpha", type=float, help="wall grid angle in degrees, in (0, 180] (default: from the log, else 90)")
    rl.add_argument("--format", choices=["bag", "mcap", "carmen"], help="default: from the file name (under .gz/.bz2), else its first bytes")
    rl.add_argument("--timestamps", nargs="+", metavar="MODE",
                    help="'recorded' (default), or 'scan-order RATE' for broken stamps (rounded, stuck): "
                         "scans in file order at RATE Hz, reference poses matched to scans by index, "
                         "odometry and IMU withheld")
    rl.add_argument("--start", help="replay from here: seconds from the log's first scan (12.5), or a scan index (300scan)")
    rl.add_argument("--end", help="replay up to here (inclusive seconds, or an exclusive scan index: 900scan)")
    rl.add_argument("--sensors", choices=["all", "laser-only"], default="all",
                    help="'all' (default): the log's IMU or wheel odometry drives the autopilot's attitude and gyro; "
                         "'laser-only' withholds them (the autopilot then says it has no gyro)")
    rl.add_argument("--sweep-s", type=float, metavar="SECONDS",
                    help="one revolution of the scanner that took the log, in seconds (default: what the "
                         "log says: a LaserScan's time_increment or scan_time, CARMEN's laser type, else a "
                         "SICK LMS's 1/75 s for CARMEN and the scan period otherwise); the emulated "
                         "scanner declares it (PP SCAN) and still sends scans at the log's rate")
    rl.set_defaults(fn=main)


def replay_log(path: Path, nav: str | None, out: Path | None, topic: str | None, fmt: str | None,
               max_ate: float = 0.5, alpha_deg: float | None = None,
               stall_timeout_s: float | None = None, timestamps: list[str] | None = None,
               start: str | None = None, end: str | None = None, sensors: str = "all",
               sweep_s: float | None = None) -> int:
    """Replay `path` into the navigator; print the report; the exit status."""
    from harness.logreplay import run as logrun
    from harness.logreplay.options import ReplayOptions, parse_bound, parse_timestamps
    from harness.logs import LogError
    from harness.process import NavigatorError

    path = Path(path)
    try:
        opts = ReplayOptions(max_ate_m=max_ate, alpha_deg=alpha_deg,
                             scan_order_hz=parse_timestamps(timestamps),
                             start=parse_bound("--start", start), end=parse_bound("--end", end),
                             sensors=sensors, sweep_s=sweep_s, **({} if stall_timeout_s is None
                                                 else {"stall_timeout_s": stall_timeout_s})).check()
        log, pp = logrun.load(path, fmt, topic, opts)
    except (UsageError, LogError) as e:
        print(f"hil replay-log: {e}", file=sys.stderr)
        return EXIT_USAGE
    try:
        result = logrun.replay(log, pp, path, nav, out, opts)
    except NavigatorError as e:
        print(f"hil replay-log: {e}", file=sys.stderr)
        return EXIT_USAGE
    print(result.report, end="")
    if not result.ran and result.nav_stderr_tail:
        print("navigator stderr (last lines):\n" + result.nav_stderr_tail, file=sys.stderr)
    return {"PASS": EXIT_PASS, "UNSCORED": EXIT_UNSCORED}.get(result.verdict, EXIT_FAIL)


def main(args: argparse.Namespace) -> int:
    return replay_log(Path(args.log), nav=args.nav, out=Path(args.out) if args.out else None,
                      topic=args.topic, fmt=args.format, max_ate=args.max_ate, alpha_deg=args.alpha,
                      timestamps=args.timestamps, start=args.start, end=args.end,
                      sensors=args.sensors, sweep_s=args.sweep_s)

"""`hil replay-log LOG`: feed a recording of real scans (ROS 1 bag, MCAP, CARMEN) to a
localize-only navigator and score it against the log's reference poses. Exit status 0 pass,
1 fail, 2 bad input."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from harness.commands.run import NAV_HELP
from harness.errors import EXIT_FAIL, EXIT_PASS, EXIT_USAGE


def add_parser(sub: argparse._SubParsersAction) -> None:
    rl = sub.add_parser("replay-log", help="feed a recording of real scans (ROS 1 bag, MCAP, CARMEN) to a navigator and score it")
    rl.add_argument("log")
    rl.add_argument("--nav", help=NAV_HELP)
    rl.add_argument("--out", help="output directory")
    rl.add_argument("--topic", help="the LaserScan topic (bags and MCAP; default: the first one), or for CARMEN the line keyword (FLASER, ROBOTLASER1, ...)")
    rl.add_argument("--max-ate", type=float, default=0.5, help="ATE RMSE bound in metres when the log has reference poses")
    rl.add_argument("--alpha", type=float, help="wall grid angle in degrees (default: from the log, else 90)")
    rl.add_argument("--format", choices=["bag", "mcap", "carmen"], help="default: from the file name")
    rl.set_defaults(fn=main)


def replay_log(path: Path, nav: str | None, out: Path | None, topic: str | None, fmt: str | None,
               max_ate: float = 0.5, alpha_deg: float | None = None,
               stall_timeout_s: float | None = None) -> int:
    """Replay `path` into the navigator; print the report; the exit status."""
    from harness.logreplay import run as logrun
    from harness.logs import LogError
    from harness.process import NavigatorError

    path = Path(path)
    try:
        log, pp = logrun.load(path, fmt, topic)
    except LogError as e:
        print(f"hil replay-log: {e}", file=sys.stderr)
        return EXIT_USAGE
    extra = {} if stall_timeout_s is None else {"stall_timeout_s": stall_timeout_s}
    try:
        result = logrun.replay(log, pp, path, nav, out, max_ate=max_ate, alpha_deg=alpha_deg, **extra)
    except NavigatorError as e:
        print(f"hil replay-log: {e}", file=sys.stderr)
        return EXIT_USAGE
    print(result.report, end="")
    if not result.ran and result.nav_stderr_tail:
        print("navigator stderr (last lines):\n" + result.nav_stderr_tail, file=sys.stderr)
    return EXIT_PASS if result.passed else EXIT_FAIL


def main(args: argparse.Namespace) -> int:
    return replay_log(Path(args.log), nav=args.nav, out=Path(args.out) if args.out else None,
                      topic=args.topic, fmt=args.format, max_ate=args.max_ate, alpha_deg=args.alpha)

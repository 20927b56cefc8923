"""`hil`: run a scenario, the pre-flight battery, the devices alone, replays, reports, goldens.

Exit status: 0 when every criterion passes, 1 when any fails, 2 for usage or configuration errors.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

EXIT_PASS, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """A bad argument, scenario or command: reported in one line, exit status 2."""


def _run(args: argparse.Namespace) -> int:
    from harness.run import RunOptions, find_scenario, run_scenario

    scenario = find_scenario(args.scenario)
    opts = RunOptions(
        nav=args.nav, mode=args.mode, speed=args.speed, seed=args.seed,
        out=Path(args.out) if args.out else None, quiet=args.quiet, gcs=args.gcs,
        golden=not args.no_golden, faketime=args.faketime,
    )
    result = run_scenario(scenario, opts)
    print(result.summary())
    return EXIT_PASS if result.passed else EXIT_FAIL


def _preflight(args: argparse.Namespace) -> int:
    from harness.preflight import run_preflight

    return run_preflight(nav=args.nav, battery=args.battery, out=Path(args.out) if args.out else None)


def _devices(args: argparse.Namespace) -> int:
    from harness.devices import serve_devices

    return serve_devices(world=args.world, pose=args.pose, links=args.link_dir, gcs=args.gcs)


def _replay(args: argparse.Namespace) -> int:
    from harness.replay import replay

    return replay(Path(args.recording), nav=args.nav)


def _replay_log(args: argparse.Namespace) -> int:
    from harness.replay_log import replay_log

    return replay_log(Path(args.log), nav=args.nav, out=Path(args.out) if args.out else None,
                      topic=args.topic, fmt=args.format, max_ate=args.max_ate, alpha_deg=args.alpha)


def _report(args: argparse.Namespace) -> int:
    from harness.rebuild import rebuild_report

    return rebuild_report(Path(args.recording), Path(args.out) if args.out else None)


def _golden(args: argparse.Namespace) -> int:
    from harness.run import update_golden

    return update_golden(args.scenario, why=args.why, nav=args.nav)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="hil", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    nav_help = "navigator command template (default: the reference orthonav); see docs/CONTRACT.md"

    r = sub.add_parser("run", help="fly one scenario and judge it")
    r.add_argument("scenario", help="a scenario file, or the name of one in fixtures/scenarios")
    r.add_argument("--nav", help=nav_help)
    r.add_argument("--mode", choices=["realtime", "accelerated", "lockstep"], help="timing mode (default: the scenario's)")
    r.add_argument("--speed", type=float, help="accelerated mode: simulated seconds per wall second")
    r.add_argument("--seed", type=int, help="override the scenario's seed")
    r.add_argument("--out", help="output directory (default: runs/<scenario>-<seed>)")
    r.add_argument("--gcs", help="also serve a ground station, e.g. udpout:127.0.0.1:14550")
    r.add_argument("--no-golden", action="store_true", help="skip the golden comparison")
    r.add_argument("--faketime", action="store_true",
                   help="run the navigator under libfaketime at the loop's speed (a navigator that reads the wall clock)")
    r.add_argument("--quiet", action="store_true", help="no progress line (the default under CI)")
    r.set_defaults(fn=_run)

    pf = sub.add_parser("preflight", help="the acceptance battery: every fixture scenario, one table")
    pf.add_argument("--nav", help=nav_help)
    pf.add_argument("--battery", default=None, help="battery file (default fixtures/preflight.toml)")
    pf.add_argument("--out", help="output directory")
    pf.set_defaults(fn=_preflight)

    d = sub.add_parser("devices", help="the emulated scanners and the stub alone, for a real driver or QGC")
    d.add_argument("--world", help="world file or scenario name (default: office_loop's)")
    d.add_argument("--pose", help="X,Y,YAW_DEG in the world (default: the scenario's start)")
    d.add_argument("--link-dir", default="/tmp/hil", help="where the stable device links go")
    d.add_argument("--gcs", default="udpout:127.0.0.1:14550", help="ground-station link")
    d.set_defaults(fn=_devices)

    rp = sub.add_parser("replay", help="re-feed a recording's device bytes; check the navigator answers identically")
    rp.add_argument("recording")
    rp.add_argument("--nav", help=nav_help)
    rp.set_defaults(fn=_replay)

    rl = sub.add_parser("replay-log", help="feed a recording of real scans (ROS 1 bag, MCAP, CARMEN) to a navigator and score it")
    rl.add_argument("log")
    rl.add_argument("--nav", help=nav_help)
    rl.add_argument("--out", help="output directory")
    rl.add_argument("--topic", help="the LaserScan topic (bags and MCAP; default: the first one), or for CARMEN the line keyword (FLASER, ROBOTLASER1, ...)")
    rl.add_argument("--max-ate", type=float, default=0.5, help="ATE RMSE bound in metres when the log has reference poses")
    rl.add_argument("--alpha", type=float, help="wall grid angle in degrees (default: from the log, else 90)")
    rl.add_argument("--format", choices=["bag", "mcap", "carmen"], help="default: from the file name")
    rl.set_defaults(fn=_replay_log)

    rr = sub.add_parser("report", help="rebuild the report and the PNG from a recording")
    rr.add_argument("recording")
    rr.add_argument("--out", help="output directory (default: beside the recording)")
    rr.set_defaults(fn=_report)

    g = sub.add_parser("golden", help="golden trajectories")
    gsub = g.add_subparsers(dest="golden_command", required=True)
    gu = gsub.add_parser("update", help="regenerate a scenario's golden by running it")
    gu.add_argument("scenario")
    gu.add_argument("--why", required=True, help="why the golden changes (kept in HISTORY.md)")
    gu.add_argument("--nav", help=nav_help)
    gu.set_defaults(fn=_golden)
    return p


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    # Ctrl-C and SIGTERM both end a run through its cleanup (the recording finalized, the
    # navigator ended), even when started from a shell that ignores SIGINT in the background.
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    from harness.faults import FaultError
    from harness.process import NavigatorError
    from harness.scenario import ScenarioError

    try:
        return int(args.fn(args))
    except (UsageError, ScenarioError, FaultError) as e:
        print(f"hil: {e}", file=sys.stderr)
        return EXIT_USAGE
    except NavigatorError as e:
        print(f"hil: {e}", file=sys.stderr)
        return EXIT_FAIL
    except KeyboardInterrupt:
        print("hil: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

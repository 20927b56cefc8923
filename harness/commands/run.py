"""`hil run SCENARIO`: fly one scenario and judge it. With `--attach` the navigator is not
started: the devices come up on their transports (`--link-h`, `--link-v`, `--mavlink`, or the
scenario's `[devices.*] link`), one JSON line says where, and a navigator started elsewhere (the
onboard computer, docs/WIRING.md) must connect within `--attach-timeout` seconds."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from harness.errors import EXIT_FAIL, EXIT_PASS

NAV_HELP = "navigator command template (default: the reference orthonav); see docs/CONTRACT.md"


def add_parser(sub: argparse._SubParsersAction) -> None:
    r = sub.add_parser("run", help="fly one scenario and judge it")
    r.add_argument("scenario", help="a scenario file, or the name of one in fixtures/scenarios")
    r.add_argument("--nav", help=NAV_HELP)
    r.add_argument("--mode", choices=["realtime", "accelerated", "lockstep"], help="timing mode (default: the scenario's)")
    r.add_argument("--speed", type=float, help="accelerated mode: simulated seconds per wall second")
    r.add_argument("--seed", type=int, help="override the scenario's seed")
    r.add_argument("--out", help="output directory (default: runs/<scenario>-<seed>)")
    r.add_argument("--gcs", help="also serve a ground station, e.g. udpout:127.0.0.1:14550")
    r.add_argument("--no-golden", action="store_true", help="skip the golden comparison")
    r.add_argument("--faketime", action="store_true",
                   help="run the navigator under libfaketime at the loop's speed (a navigator that reads the wall clock)")
    r.add_argument("--quiet", action="store_true", help="no progress line (the default under CI)")
    r.add_argument("--attach", action="store_true",
                   help="do not start the navigator: serve the devices, print where, wait for one (realtime only)")
    r.add_argument("--link-h", help="with --attach: the horizontal scanner's transport, e.g. tcp:127.0.0.1:10940")
    r.add_argument("--link-v", help="with --attach: the vertical scanner's transport, e.g. serial:/dev/ttyUSB0:115200")
    r.add_argument("--mavlink", help="with --attach: the stub's companion link, e.g. udpin:127.0.0.1:14540")
    r.add_argument("--attach-timeout", type=float, default=20.0,
                   help="with --attach: wall seconds for the navigator to connect (default 20)")
    r.set_defaults(fn=main)


def main(args: argparse.Namespace) -> int:
    from harness.errors import UsageError
    from harness.fixtures import find_scenario
    from harness.run import RunOptions, run_scenario

    links = {"lidar_h": args.link_h, "lidar_v": args.link_v, "mavlink": args.mavlink}
    if not args.attach and any(links.values()):
        raise UsageError("--link-h, --link-v and --mavlink go with --attach")
    scenario = find_scenario(args.scenario)
    opts = RunOptions(
        nav=args.nav, mode=args.mode, speed=args.speed, seed=args.seed,
        out=Path(args.out) if args.out else None, quiet=args.quiet, gcs=args.gcs,
        golden=not args.no_golden and not args.attach, faketime=args.faketime,
        attach=args.attach, links={k: v for k, v in links.items() if v},
        attach_timeout_s=args.attach_timeout,
        on_attach=lambda where: print(json.dumps({"attach": where}), flush=True),
    )
    result = run_scenario(scenario, opts)
    print(result.summary())
    return EXIT_PASS if result.passed else EXIT_FAIL

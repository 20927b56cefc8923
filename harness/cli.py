"""`hil`: run a scenario, the pre-flight battery, the devices alone, replays, reports, goldens.

Exit status: 0 when every criterion passes, 1 when any fails, 2 for usage or configuration errors,
3 for a replayed log that has no reference to be judged against (UNSCORED), 130 after Ctrl-C
(SIGINT) and 143 after SIGTERM: every flight ended, every navigator and device with it, what was
recorded kept.
"""

from __future__ import annotations

import argparse
import sys

from harness import interrupt
from harness.commands import (
    devices,
    fuzz,
    golden,
    preflight,
    replay,
    replay_log,
    report,
    run,
    sweep,
)
from harness.errors import EXIT_FAIL, EXIT_USAGE, UsageError

# In the order `hil --help` lists them.
COMMANDS = (run, preflight, sweep, fuzz, devices, replay, replay_log, report, golden)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="hil", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    # Ctrl-C and SIGTERM both end a run through its cleanup (the recording finalized, the
    # navigator ended), even when started from a shell that ignores SIGINT in the background.
    interrupt.install()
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
        print(f"hil: interrupted by {interrupt.description()}: every flight and navigator ended, "
              "recordings kept", file=sys.stderr)
        return interrupt.exit_status()


if __name__ == "__main__":
    sys.exit(main())

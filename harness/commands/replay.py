"""`hil replay RUN.mcap`: re-feed a recording's device bytes; check the navigator answers
identically (exit 0), or say where it first differs (exit 1)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from harness.commands.run import NAV_HELP
from harness.errors import EXIT_FAIL, EXIT_PASS, EXIT_USAGE


def add_parser(sub: argparse._SubParsersAction) -> None:
    rp = sub.add_parser("replay", help="re-feed a recording's device bytes; check the navigator answers identically")
    rp.add_argument("recording")
    rp.add_argument("--nav", help=NAV_HELP)
    rp.set_defaults(fn=main)


def replay(recording: Path, nav: str | None) -> int:
    from harness.record import read_run
    from harness.replay import replay_bytes

    rec = read_run(recording)
    if not rec.raw:
        print(f"hil replay: {recording} holds no raw device bytes", file=sys.stderr)
        return EXIT_USAGE
    outcome = replay_bytes(rec, nav)
    if not outcome.identical:
        problem = "".join(f"\n  {link}: {what}" for link, what in outcome.differences.items())
        print(f"replay of {recording}: NOT identical{problem}")
        return EXIT_FAIL
    print(f"replay of {recording}: identical ({outcome.expected_bytes} navigator bytes on "
          f"{outcome.links} links)")
    return EXIT_PASS


def main(args: argparse.Namespace) -> int:
    return replay(Path(args.recording), nav=args.nav)

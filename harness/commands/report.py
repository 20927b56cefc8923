"""`hil report RUN.mcap`: rebuild the verdict, the report files and the PNG from a recording."""

from __future__ import annotations

import argparse
from pathlib import Path

from harness.errors import EXIT_FAIL, EXIT_PASS


def add_parser(sub: argparse._SubParsersAction) -> None:
    rr = sub.add_parser("report", help="rebuild the report and the PNG from a recording")
    rr.add_argument("recording")
    rr.add_argument("--out", help="output directory (default: beside the recording)")
    rr.set_defaults(fn=main)


def rebuild_report(recording: Path, out: Path | None) -> int:
    from harness.rebuild import rebuild
    from harness.report import table

    verdict, title, files = rebuild(recording, out)
    print(table(verdict, title))
    for k, v in files.items():
        print(f"  {k}: {v}")
    return EXIT_PASS if verdict.passed else EXIT_FAIL


def main(args: argparse.Namespace) -> int:
    return rebuild_report(Path(args.recording), Path(args.out) if args.out else None)

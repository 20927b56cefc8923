"""Recorded laser logs: one common `LaserLog` type and a reader per file format.

A `LaserLog` is what a replay needs from a recording, whatever wrote it: the horizontal scans
(time, beam geometry, ranges in metres) and, when the recording has them, reference poses
(t, x, y, yaw) in the recording's own frame. Readers: ROS 1 bags (`bag`), MCAP with ROS 1, ROS 2
or our own Foxglove channels (`mcapfile`), CARMEN text logs (`carmen`). Every reader raises
`LogError` naming the file, the line or topic, and what was wrong.
"""

from __future__ import annotations

from pathlib import Path

from harness.logs.model import LaserLog, LogError, Scan

FORMATS = ("bag", "mcap", "carmen")
# File suffixes taken for each format when --format is not given.
SUFFIXES = {".bag": "bag", ".mcap": "mcap", ".log": "carmen", ".clf": "carmen", ".carmen": "carmen"}

__all__ = ["LaserLog", "LogError", "Scan", "detect_format", "read_log"]


def detect_format(path: Path, fmt: str | None = None) -> str:
    """The format named, or the one the suffix (then the first bytes) says."""
    if fmt is not None:
        if fmt not in FORMATS:
            raise LogError(f"{path}: format {fmt!r}: expected one of {', '.join(FORMATS)}")
        return fmt
    by_suffix = SUFFIXES.get(path.suffix.lower())
    if by_suffix:
        return by_suffix
    try:
        head = path.read_bytes()[:16]
    except OSError as e:
        raise LogError(f"{path}: cannot read: {e.strerror or e}") from None
    if head.startswith(b"#ROSBAG V2.0"):
        return "bag"
    if head.startswith(b"\x89MCAP"):
        return "mcap"
    return "carmen"  # a text log has no magic; its reader says what is wrong if it is not one


def read_log(path: str | Path, fmt: str | None = None, topic: str | None = None) -> LaserLog:
    """Read a recording of any supported format into a checked `LaserLog`."""
    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: no such file")
    kind = detect_format(path, fmt)
    if kind == "bag":
        from harness.logs.bag import read_bag

        log = read_bag(path, topic)
    elif kind == "mcap":
        from harness.logs.mcapfile import read_mcap

        log = read_mcap(path, topic)
    else:
        from harness.logs.carmen import read_carmen

        log = read_carmen(path, topic)
    return log.check()

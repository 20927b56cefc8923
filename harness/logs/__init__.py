"""Recorded laser logs: one common `LaserLog` type and a reader per file format.

A `LaserLog` is what a replay needs from a recording, whatever wrote it: the horizontal scans
(time, beam geometry, ranges in metres) and, when the recording has them, reference poses
(t, x, y, yaw) in the recording's own frame. Readers: ROS 1 bags (`bag`), MCAP with ROS 1, ROS 2
or our own Foxglove channels (`mcapfile`), CARMEN text logs (`carmen`). Every reader raises
`LogError` naming the file, the line or topic, and what was wrong. A `.gz` or `.bz2` file is
read as the format under its compression suffix (`compression`).
"""

from __future__ import annotations

from pathlib import Path

from harness.logs import compression
from harness.logs.model import Bound, LaserLog, LogError, Scan

FORMATS = ("bag", "mcap", "carmen")
# File suffixes taken for each format when --format is not given.
SUFFIXES = {".bag": "bag", ".mcap": "mcap", ".log": "carmen", ".clf": "carmen", ".carmen": "carmen"}

__all__ = ["Bound", "LaserLog", "LogError", "Scan", "detect_format", "read_log"]


def detect_format(path: Path, fmt: str | None = None) -> str:
    """The format named, or the one the suffix (under a compression suffix) says, else the one
    the first (decompressed) bytes say."""
    if fmt is not None:
        if fmt not in FORMATS:
            raise LogError(f"{path}: format {fmt!r}: expected one of {', '.join(FORMATS)}")
        return fmt
    by_suffix = SUFFIXES.get(Path(compression.inner_name(path)).suffix.lower())
    if by_suffix:
        return by_suffix
    if compression.compression_of(path):
        head = compression.head(path)
    else:
        try:
            with open(path, "rb") as f:
                head = f.read(16)
        except OSError as e:
            raise LogError(f"{path}: cannot read: {e.strerror or e}") from None
    if head.startswith((b"#ROSBAG", b"#ROSRECORD")):
        return "bag"  # any version: the bag reader names the one it cannot read
    if head.startswith(b"\x89MCAP"):
        return "mcap"
    return "carmen"  # a text log has no magic; its reader says what is wrong if it is not one


def read_log(path: str | Path, fmt: str | None = None, topic: str | None = None,
             scan_order_hz: float | None = None) -> LaserLog:
    """Read a recording of any supported format into a checked `LaserLog`. With
    `scan_order_hz`, the stamps are replaced by file order at that rate (`in_scan_order`)."""
    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: no such file")
    kind = detect_format(path, fmt)
    if compression.compression_of(path):
        with compression.decompressed(path) as plain:
            try:
                log = _read(kind, plain, topic)
            except LogError as e:  # name the file the user gave, not the temporary copy
                raise LogError(str(e).replace(str(plain), str(path))) from None
        log.source = path
        log.notes = [n.replace(str(plain), str(path)) for n in log.notes]
    else:
        log = _read(kind, path, topic)
    if scan_order_hz is not None:
        log.in_scan_order(scan_order_hz)
    return log.check()


def _read(kind: str, path: Path, topic: str | None) -> LaserLog:
    if kind == "bag":
        from harness.logs.bag import read_bag

        return read_bag(path, topic)
    if kind == "mcap":
        from harness.logs.mcapfile import read_mcap

        return read_mcap(path, topic)
    from harness.logs.carmen import read_carmen

    return read_carmen(path, topic)

"""Ctrl-C and SIGTERM for the `hil` process: while a session drives a navigator they only ask it
to stop (the drive loop ends at its next turn with an "interrupted" end); otherwise they raise
KeyboardInterrupt as usual.

An exception raised from a signal handler can land anywhere, for example between taking and
releasing the lock inside `subprocess.Popen.poll`, which the drive loop calls on every turn; the
lock then stays taken and the clean-up's `wait` for the navigator blocks for ever. A request
the loop reads at a point of its own choosing cannot.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from types import FrameType

_requested = False
_driving = 0


def on_signal(signum: int, frame: FrameType | None) -> None:
    global _requested
    _requested = True
    if _driving == 0:
        raise KeyboardInterrupt


def install() -> None:
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)


def requested() -> bool:
    return _requested


@contextlib.contextmanager
def driving() -> Iterator[None]:
    """While inside, a signal only asks the drive loop to stop."""
    global _driving
    _driving += 1
    try:
        yield
    finally:
        _driving -= 1

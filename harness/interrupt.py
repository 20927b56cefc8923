"""Ctrl-C and SIGTERM for the `hil` process: while a session drives a navigator they only ask it
to stop (the drive loop ends at its next turn with an "interrupted" end); otherwise they raise
KeyboardInterrupt as usual.

An exception raised from a signal handler can land anywhere, for example between taking and
releasing the lock inside `subprocess.Popen.poll`, which the drive loop calls on every turn; the
lock then stays taken and the clean-up's `wait` for the navigator blocks for ever. A request
the loop reads at a point of its own choosing cannot.

A battery's worker process (harness/pool.py) never raises from a handler: the battery's process
alone decides, and tells each worker once with SIGTERM (Ctrl-C reaches the whole foreground
group, so a worker ignores SIGINT). A worker in a flight ends it at the drive loop's next turn,
or finishes the flight's files if the loop is over, and reports the interrupt; the battery then
ends its idle workers through the pool. Told by the kernel that the battery's process died
(harness/pool.py), a worker exits once no flight of it is open, since no one else will end it.

The exit status after a signal is 128 plus its number (130 for SIGINT, 143 for SIGTERM), as a
shell reports a process the signal ended.
"""

from __future__ import annotations

import contextlib
import os
import signal
from collections.abc import Iterator
from types import FrameType

_requested = False
_signum: int | None = None
_driving = 0
_flying = 0
_battery: int | None = None  # in a battery's worker: the battery's process


def _note(signum: int) -> None:
    global _requested, _signum
    _requested = True
    if _signum is None:
        _signum = signum


def on_signal(signum: int, frame: FrameType | None) -> None:
    _note(signum)
    if _driving == 0:
        raise KeyboardInterrupt


def on_worker_signal(signum: int, frame: FrameType | None) -> None:
    _note(signum)
    if _flying == 0:
        _exit_if_orphaned()


def _exit_if_orphaned() -> None:
    if _battery is not None and os.getppid() != _battery:
        os._exit(exit_status())  # nothing of a run is open, and no one is left to tell


def install() -> None:
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)


def install_worker(battery: int) -> None:
    global _battery
    _battery = battery
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, on_worker_signal)


def requested() -> bool:
    return _requested


def exit_status() -> int:
    """128 plus the number of the first signal received (130, as after Ctrl-C, if none was)."""
    return 128 + (_signum if _signum is not None else signal.SIGINT)


def description() -> str:
    """Which signal ended the process, in a few words."""
    if _signum is None or _signum == signal.SIGINT:
        return "SIGINT (Ctrl-C)"
    return signal.Signals(_signum).name


@contextlib.contextmanager
def driving() -> Iterator[None]:
    """While inside, a signal only asks the drive loop to stop."""
    global _driving
    _driving += 1
    try:
        yield
    finally:
        _driving -= 1


@contextlib.contextmanager
def flying() -> Iterator[None]:
    """A battery worker inside one flight: a signal asks the flight to end; once the flight's
    files are written, a worker whose battery has died exits."""
    global _flying
    _flying += 1
    try:
        yield
    finally:
        _flying -= 1
        if _requested and _flying == 0:
            _exit_if_orphaned()

"""When a lockstep loop that reads only while held takes in a client hanging up.

Its bytes are read only while simulated time holds (`EventLoop.read_only_while_held`); so is its
hang-up, or a navigator that answers a scan and exits would end its devices at that scan or at
the next one, by how soon it exited on this machine. And not at a hold its last bytes release:
at each look (every iteration the hold stands) every descriptor is polled in one call (a poll
delivers a pty's input still in flight), everything readable is read, and only if the hold still
stands is a hang-up taken in, and only one seen at the look before too: whatever the client
wrote before hanging up was readable at that look, on every descriptor, and has been read since.
"""

from __future__ import annotations

import select
import selectors
from collections.abc import Callable, Iterable, Mapping
from typing import Protocol


class Watched(Protocol):
    """What a look needs of a device (a `loop.Device`)."""

    def on_ready(self, fd: int, events: int, now: float) -> None: ...

    def poll_connection(self, now: float) -> None: ...


class HangUps:
    """The descriptors a loop has registered, and those seen hung up at the last look."""

    def __init__(self) -> None:
        self._poll = select.poll()
        self._seen: set[int] = set()

    def watch(self, fd: int) -> None:
        self._poll.register(fd, select.POLLIN)

    def forget(self, fd: int) -> None:
        self._poll.unregister(fd)
        self._seen.discard(fd)

    def look(self, registered: Mapping[int, tuple[int, Watched]], devices: Iterable[Watched],
             released: Callable[[], bool], now: float) -> bool:
        """Read what is readable on every `registered` descriptor, then, unless that
        `released()` the hold, take in the hang-ups seen twice (each device's
        `poll_connection`, in the loop's order); whether the hold is released."""
        looks = dict(self._poll.poll(0)) if registered else {}
        for fd, revents in looks.items():
            entry = registered.get(fd)
            if entry is not None and revents & select.POLLIN:
                entry[1].on_ready(fd, selectors.EVENT_READ, now)
        hung = {fd for fd, revents in looks.items() if revents & select.POLLHUP}
        twice, self._seen = hung & self._seen, hung
        if released():
            return True
        if not twice:
            return False
        gone = {id(registered[fd][1]) for fd in twice}
        for d in [d for d in devices if id(d) in gone]:
            d.poll_connection(now)
        return released()

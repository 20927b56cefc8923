"""What a byte-stream transport shares: its output queue (emulators/outqueue.py), the receive
accounting and the event loop's interface over one descriptor.

Time is simulated time passed in by the caller; nothing here reads the wall clock.
"""

from __future__ import annotations

import selectors
from collections.abc import Callable

from emulators.outqueue import OutQueue, Tap


class QueuedPort:
    """What a byte-stream transport (TCP, a serial device) shares: the output queue, the receive
    accounting, and the event loop's interface over one descriptor. A subclass says which
    descriptor is live (`_fileno`, None while there is no client or device), how bytes go out
    (`_raw_write`), how they come in (`_read_available`, handing each read to `_received`), and
    what a failed write means (`_write_failed`)."""

    out: OutQueue
    tap: Tap | None
    on_bytes: Callable[[bytes, float], None] | None
    rx_bytes: int

    def _fileno(self) -> int | None:
        raise NotImplementedError

    def _raw_write(self, chunk: bytes) -> int:
        raise NotImplementedError

    def _read_available(self, now: float) -> None:
        raise NotImplementedError

    def _write_failed(self, now: float) -> None:
        raise NotImplementedError

    @property
    def dropped_bytes(self) -> int:
        return self.out.dropped_bytes

    @property
    def tx_bytes(self) -> int:
        return self.out.tx_bytes

    @property
    def queued_bytes(self) -> int:
        return self.out.queued_bytes

    def write(self, data: bytes, now: float) -> bool:
        """Queue bytes for the other end. Dropped (and counted) if nobody is there or the queue
        is full."""
        if not data:
            return True
        if self._fileno() is None:
            self.out.dropped_bytes += len(data)
            return False
        if not self.out.put(data):
            return False
        self._flush(now)
        return True

    def _flush(self, now: float) -> None:
        if self._fileno() is None:
            return
        try:
            self.out.flush(self._raw_write, now, self.tap)
        except OSError:
            self._write_failed(now)

    def _received(self, data: bytes, now: float) -> None:
        self.rx_bytes += len(data)
        if self.tap is not None:
            self.tap("rx", data, now)
        if self.on_bytes is not None:
            self.on_bytes(data, now)

    # --- event-loop interface -----------------------------------------------------------------

    def next_event_time(self) -> float | None:
        # A lost device or client is noticed by `poll_connection` (every loop iteration), never
        # on a timed event: in lockstep a timed event would move simulated time.
        return self.out.next_event_time()

    def advance(self, now: float) -> None:
        self._flush(now)

    def selector_events(self) -> list[tuple[int, int]]:
        fd = self._fileno()
        if fd is None:
            return []
        events = selectors.EVENT_READ
        if self.out.wants_write_event:
            events |= selectors.EVENT_WRITE
        return [(fd, events)]

    def on_ready(self, fd: int, events: int, now: float) -> None:
        if fd != self._fileno():
            return
        if events & selectors.EVENT_READ:
            self._read_available(now)
        if events & selectors.EVENT_WRITE:
            self._flush(now)

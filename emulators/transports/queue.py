"""The output side every transport shares: a bounded queue of writes, flushed without blocking,
optionally paced at a line's bit rate (10 bits per byte, bursts of 64 bytes), as `PtyPort` does.

Time is simulated time passed in by the caller; nothing here reads the wall clock.
"""

from __future__ import annotations

import errno
import selectors
from collections import deque
from collections.abc import Callable

BITS_PER_BYTE = 10  # start bit, 8 data bits, stop bit
PACED_BURST = 64  # bytes per burst on a paced line

Tap = Callable[[str, bytes, float], None]
# Writes bytes to the descriptor; returns how many it took (raises BlockingIOError when none).
Writer = Callable[[bytes], int]


class OutQueue:
    """Bounded output: whole writes beyond `limit` are dropped and counted (a real device drops
    what the host does not read)."""

    def __init__(self, limit: int, baud: int | None = None) -> None:
        self.limit = limit
        self.baud = baud
        self.dropped_bytes = 0
        self.tx_bytes = 0
        self._queue: deque[bytes] = deque()
        self._queued = 0
        self._paced_until = 0.0

    @property
    def queued_bytes(self) -> int:
        return self._queued

    def __bool__(self) -> bool:
        return bool(self._queue)

    def put(self, data: bytes) -> bool:
        if self._queued + len(data) > self.limit:
            self.dropped_bytes += len(data)
            return False
        self._queue.append(data)
        self._queued += len(data)
        return True

    def clear(self) -> None:
        self._queue.clear()
        self._queued = 0

    def flush(self, write: Writer, now: float, tap: Tap | None) -> None:
        """Write what the descriptor takes now (and, when paced, what the line is free for)."""
        while self._queue:
            chunk = self._queue[0]
            if self.baud:
                if now < self._paced_until:
                    return
                chunk = chunk[:PACED_BURST]
            try:
                n = write(chunk)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as e:
                if e.errno in (errno.EIO, errno.EAGAIN):
                    return
                raise
            if n <= 0:
                return
            if tap is not None:
                tap("tx", chunk[:n], now)
            self.tx_bytes += n
            self._queued -= n
            if self.baud:
                self._paced_until = now + n * BITS_PER_BYTE / self.baud
            if n < len(self._queue[0]):
                self._queue[0] = self._queue[0][n:]
                if not self.baud:
                    return
            else:
                self._queue.popleft()

    def next_event_time(self) -> float | None:
        """When a paced queue can send more; None when nothing waits on simulated time."""
        if self._queue and self.baud:
            return self._paced_until
        return None

    @property
    def wants_write_event(self) -> bool:
        """Unpaced output waits for the descriptor to be writable; paced output for time."""
        return bool(self._queue) and not self.baud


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

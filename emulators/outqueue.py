"""Bounded output every port shares, the pty's and each transport's: a queue of whole writes,
flushed without blocking, optionally paced at a line's bit rate (10 bits per byte, bursts of 64
bytes).

Time is simulated time passed in by the caller; nothing here reads the wall clock.
"""

from __future__ import annotations

import errno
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

    def keep(self, data: bytes) -> None:
        """Bytes at the end of the queue whatever the limit: the rest of a partial write, or
        bytes the caller has held against the limit itself (the pty counts its drops apart)."""
        self._queue.append(data)
        self._queued += len(data)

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

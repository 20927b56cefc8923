"""A serial device on a pseudo-terminal: the emulator holds the master, a client opens the slave.

Why each piece is here (measured on Linux, see docs/SCIP.md section 7.3):
- the slave is set raw at once, before any client opens it, or the line discipline echoes our own
  output back to us and turns a client's LF into CRLF;
- the emulator never keeps a slave fd open, so poll(master) reports POLLHUP exactly while no
  client has the port open: that is how a client opening and closing is seen;
- a real device drops what the host does not read, so output goes through a bounded queue that
  drops whole writes beyond its limit and counts the bytes, and nothing is queued while no client
  is connected (stale scans must not reach the next client);
- RS-232 links can be paced at a baud rate (10 bits per byte); USB CDC-ACM devices are not.
- with an `OutputBatch` (emulators/batch.py; the lockstep rig sets one), what an unpaced port
  is given while its queue is empty waits for the end of the loop's iteration and goes out in
  one write: the same bytes in the same order at the same simulated instants, in fewer system
  calls.
- closing the master hangs the client's end up and discards what it has not read, so with
  `defer_unplug` (the lockstep rig sets it) an unplug drops the link and all later output at
  once but closes the master only when told, once the client has read the rest;
- with an `Emitter` (the realtime rig sets one), output is handed over with its simulated time
  and written by the emitter's thread at that instant's wall time (emulators/emitter.py): the
  loop runs ahead, so a scan leaves on its period however long the loop took to make it.

Time: the port never reads the wall clock. Pacing uses the simulated time passed to `write` and
`advance`; the event loop decides how simulated time relates to the wall.
"""

from __future__ import annotations

import contextlib
import errno
import os
import select
import selectors
import tty
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from emulators.outqueue import OutQueue

if TYPE_CHECKING:
    from emulators.batch import OutputBatch
    from emulators.emitter import Emitter


class PtyPort:
    """One emulated serial port. Not thread safe: driven by one event loop."""

    def __init__(
        self,
        link: str | os.PathLike[str] | None = None,
        *,
        out_limit: int = 65536,
        baud: int | None = None,
        on_bytes: Callable[[bytes, float], None] | None = None,
        on_connect: Callable[[float], None] | None = None,
        on_disconnect: Callable[[float], None] | None = None,
        tap: Callable[[str, bytes, float], None] | None = None,
    ) -> None:
        self.link = Path(link) if link is not None else None
        self.on_bytes = on_bytes
        self.on_connect = on_connect
        self.on_disconnect = on_disconnect
        self.tap = tap  # sees every byte each way: ("rx" | "tx", bytes, sim time)
        self._dropped = 0
        self._tx_direct = 0  # written past the queue: in one batch write, or by the emitter
        self.rx_bytes = 0
        self.connects = 0
        self.plugs = 0  # ptys this port has had: more than one after a replug
        self.connects_this_plug = 0  # clients that opened the current pty
        self.connected = False
        self.out = OutQueue(out_limit, baud)
        # Deferred writes (data, sim time) while `batch` is set; see the module docstring.
        self.batch: OutputBatch | None = None
        self._pending: list[tuple[bytes, float]] = []
        # Realtime: writes go out at their wall instant from the emitter's thread (unpaced only).
        self.emitter: Emitter | None = None
        self._master: int | None = None
        self._poller: select.poll | None = None
        self._poller_fd: int | None = None
        self.slave_path = ""
        # Lockstep: set by the harness, `unplug` leaves the master open and hands the port to it;
        # it calls `finish_unplug` once the client has read every byte written before. A pty's
        # hang-up discards what its client has not read yet, so closing at once would race the
        # client's reading of the last bytes (a scan written at the unplug's instant).
        self.defer_unplug: Callable[[PtyPort, float], None] | None = None
        self.unplugging = False
        self._open_pty()

    # --- lifecycle -------------------------------------------------------------------------

    def _open_pty(self) -> None:
        master, slave = os.openpty()
        try:
            tty.setraw(slave)
            self.slave_path = os.ttyname(slave)
        finally:
            os.close(slave)  # keep no slave fd, so POLLHUP means "no client"
        os.set_blocking(master, False)
        self._master = master
        self.connected = False
        self.plugs += 1
        self.connects_this_plug = 0
        if self.link is not None:
            self._point_link()

    def _point_link(self) -> None:
        assert self.link is not None
        self.link.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.link.with_name(f".{self.link.name}.{os.getpid()}.tmp")
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        tmp.symlink_to(self.slave_path)
        os.replace(tmp, self.link)  # atomic: a client never sees a missing or half-made link

    @property
    def dropped_bytes(self) -> int:
        """Bytes lost: no client, a full queue, or a client gone while the emitter wrote."""
        return self._dropped + (self.emitter.dropped_bytes(self) if self.emitter is not None else 0)

    @property
    def path(self) -> str:
        """The path a client should open: the stable link if there is one, else the slave."""
        return str(self.link) if self.link is not None else self.slave_path

    @property
    def is_open(self) -> bool:
        """Whether the device is plugged in (an unplugged one may still be closing)."""
        return self._master is not None and not self.unplugging

    @property
    def master_fd(self) -> int | None:
        """The master's descriptor (None while unplugged), for a harness that inspects the line."""
        return self._master

    def close(self) -> None:
        """Close the master (a client sees EIO / hang-up) and remove the link if it is ours."""
        self.flush_pending()  # what was written before closing went out before it
        if self.emitter is not None:
            self.emitter.finish(self)  # early, rather than after the close or never
        if self._master is not None:
            os.close(self._master)
            self._master = None
            self._poller = self._poller_fd = None
        self._drop_queue()
        self.connected = False
        self.unplugging = False
        self._unlink()

    def _unlink(self) -> None:
        if self.link is not None:
            with contextlib.suppress(FileNotFoundError):
                if os.readlink(self.link) == self.slave_path:
                    self.link.unlink()

    def unplug(self, now: float) -> None:
        """Like pulling the USB cable: the device node and the link disappear. With
        `defer_unplug` set and a client connected, what was written so far goes out, nothing
        more is written or read, the link goes, and the master closes at `finish_unplug`."""
        was = self.connected
        if self.defer_unplug is None or not was or self._master is None:
            self.close()
        else:
            self.flush_pending()
            self._drop_queue()
            self.connected = False  # writes are dropped and nothing is read from here on
            self.unplugging = True
            self._unlink()
        if was and self.on_disconnect is not None:
            self.on_disconnect(now)
        if self.unplugging and self.defer_unplug is not None:
            self.defer_unplug(self, now)

    def finish_unplug(self) -> None:
        """Close the master of a port `unplug` left closing (the client sees its hang-up)."""
        if self.unplugging:
            self.close()

    def replug(self) -> None:
        """Re-enumeration: a new pty appears at the same stable link."""
        self.finish_unplug()
        if self._master is None:
            self._open_pty()

    def __enter__(self) -> PtyPort:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- connection state ------------------------------------------------------------------

    def poll_connection(self, now: float) -> None:
        """Check POLLHUP on the master and report a client arriving or leaving."""
        if self._master is None or self.unplugging:
            return
        p = self._poller
        if p is None or self._poller_fd != self._master:
            p = self._poller = select.poll()  # one per master: polled on every loop iteration
            self._poller_fd = self._master
            p.register(self._master, select.POLLIN | select.POLLHUP)
        revents = 0
        for _fd, ev in p.poll(0):
            revents |= ev
        hung_up = bool(revents & select.POLLHUP)
        if not hung_up and not self.connected:
            # Connect before reading: a device that answers the first bytes at once must find
            # the port connected, or its reply is dropped as "no client".
            self.connected = True
            self.connects += 1
            self.connects_this_plug += 1
            if self.on_connect is not None:
                self.on_connect(now)
        if hung_up and revents & select.POLLIN:
            # A client's last bytes before it hung up still count. Otherwise bytes are read when
            # the loop dispatches readiness, which is when it has decided they may be taken in.
            self._read_available(now)
        if hung_up and self.connected:
            self.connected = False
            self._drop_queue()
            if self.on_disconnect is not None:
                self.on_disconnect(now)

    # --- data --------------------------------------------------------------------------------

    def write(self, data: bytes, now: float) -> bool:
        """Queue bytes for the client. Dropped (and counted) if no client or the queue is full."""
        if not data:
            return True
        if self._master is None or not self.connected:
            self._dropped += len(data)
            return False
        if self.emitter is not None and not self.baud:
            return self._hand_over(self.emitter, data, now)
        if self.out.queued_bytes + len(data) > self.out_limit:
            self._dropped += len(data)
            return False
        if self.batch is not None and not self.baud and not self.out:
            if not self._pending:
                self.batch.add(self)
            self._pending.append((data, now))
            return True
        self.out.keep(data)  # within the limit, checked above
        self._flush(now)
        return True

    def _hand_over(self, emitter: Emitter, data: bytes, now: float) -> bool:
        # The same limit as the queue's: what the client has not taken yet counts against it.
        if emitter.pending_bytes(self) + len(data) > self.out_limit:
            self._dropped += len(data)
            return False
        assert self._master is not None
        emitter.submit(self, self._master, data, now)
        # Counted and recorded as sent at `now`, the instant the emitter writes them at.
        self._tx_direct += len(data)
        if self.tap is not None:
            self.tap("tx", data, now)
        return True

    def _drop_queue(self) -> None:
        self.out.clear()
        self._pending.clear()
        if self.emitter is not None:
            self.emitter.discard(self)

    def flush_pending(self) -> None:
        """Write the deferred output in one write. The tap sees it as the wire does: one chunk
        per simulated instant. What the client cannot take yet is queued, as for `write`."""
        pending = self._pending
        if not pending:
            return
        self._pending = []
        if self._master is None:
            return
        data = pending[0][0] if len(pending) == 1 else b"".join(d for d, _ in pending)
        try:
            n = os.write(self._master, data)
        except BlockingIOError:
            n = 0
        except OSError as e:
            if e.errno not in (errno.EIO, errno.EAGAIN):
                raise
            n = 0
        self._tx_direct += n
        if self.tap is not None and n:
            # One tap per run of writes at the same instant, up to what was written.
            start, t = 0, pending[0][1]
            end = 0
            for d, t_d in pending:
                if end >= n:
                    break
                if t_d != t:
                    self.tap("tx", data[start:end], t)
                    start, t = end, t_d
                end = min(n, end + len(d))
            self.tap("tx", data[start:end], t)
        if n < len(data):
            # The rest waits in the queue, as an unpaced write that did not fit would.
            off = 0
            for d, _ in pending:
                if off + len(d) > n:
                    self.out.keep(d[max(0, n - off):])
                off += len(d)

    @property
    def baud(self) -> int | None:
        return self.out.baud

    @property
    def out_limit(self) -> int:
        return self.out.limit

    @property
    def tx_bytes(self) -> int:
        return self._tx_direct + self.out.tx_bytes

    @property
    def queued_bytes(self) -> int:
        return self.out.queued_bytes + (self.emitter.pending_bytes(self) if self.emitter is not None else 0)

    def _flush(self, now: float) -> None:
        if self._master is None:
            return
        master = self._master
        self.out.flush(lambda chunk: os.write(master, chunk), now, self.tap)

    def _read_available(self, now: float) -> None:
        if self._master is None:
            return
        while True:
            try:
                data = os.read(self._master, 65536)
            except BlockingIOError:
                return
            except OSError as e:
                if e.errno == errno.EIO:  # no client: nothing to read
                    return
                raise
            if not data:
                return
            self.rx_bytes += len(data)
            if self.tap is not None:
                self.tap("rx", data, now)
            if self.on_bytes is not None:
                self.on_bytes(data, now)

    # --- event-loop interface -----------------------------------------------------------------

    def next_event_time(self) -> float | None:
        """When a paced queue can send more; None when nothing waits on simulated time."""
        return self.out.next_event_time()

    def advance(self, now: float) -> None:
        self._flush(now)

    def selector_events(self) -> list[tuple[int, int]]:
        """File descriptors to watch. Only while a client is connected: a master without a client
        is always readable (EIO) and would spin the loop; hang-ups are polled instead."""
        if self._master is None or not self.connected:
            return []
        events = selectors.EVENT_READ
        if self.out.wants_write_event:
            events |= selectors.EVENT_WRITE
        return [(self._master, events)]

    def on_ready(self, fd: int, events: int, now: float) -> None:
        if events & selectors.EVENT_READ:
            self._read_available(now)
        if events & selectors.EVENT_WRITE:
            self._flush(now)

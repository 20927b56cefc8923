"""A device on a TCP port, as Hokuyo's Ethernet scanners (UTM-30LX-EW, UST series) and PX4's
MAVLink TCP server offer one: the emulator listens, one client at a time is served.

It has the interface of `emulators.pty.PtyPort` that the devices use (write, on_bytes,
connected/connects, the loop's Device methods, close, path), so a device built for a pty serves
TCP unchanged.

A second client while one is connected (docs/WIRING.md 3): with `second="takeover"` (the
default) the new connection replaces the old, which is closed, as when a driver restarts and its
old connection has not been noticed yet; the device sees a disconnect (its stream stops, pitfall
1) and a new client. With `second="wait"` the second connection stays in the listen backlog,
connected at the TCP level but unanswered, until the first closes: what seqsense/urg_stamped's
`urg_sim` (modelled on the UTM-30LX-EW and the UST series) does. Which of the two a given
firmware does is INFERRED; both are here so a driver can be tested against either.

Connections are seen in `poll_connection` (a non-blocking accept and a hang-up poll each loop
iteration), not as read readiness, so lockstep's deferred reads never hold up a connect.
"""

from __future__ import annotations

import errno
import select
import socket
from collections.abc import Callable

from emulators.outqueue import OutQueue, Tap
from emulators.transports.queue import QueuedPort

DEFAULT_PORT = 10940  # Hokuyo's SCIP port on the Ethernet models
SECOND_POLICIES = ("takeover", "wait")
_HUP = select.POLLHUP | select.POLLERR | getattr(select, "POLLRDHUP", 0x2000)


class TcpPort(QueuedPort):
    """One TCP server port with at most one client. Not thread safe: driven by one loop."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
        *,
        out_limit: int = 65536,
        on_bytes: Callable[[bytes, float], None] | None = None,
        on_connect: Callable[[float], None] | None = None,
        on_disconnect: Callable[[float], None] | None = None,
        tap: Tap | None = None,
        second: str = "takeover",
    ) -> None:
        if second not in SECOND_POLICIES:
            raise ValueError(f"second={second!r}: expected one of {', '.join(SECOND_POLICIES)}")
        self.host = host
        self.requested_port = port
        self.second = second
        self.on_bytes = on_bytes
        self.on_connect = on_connect
        self.on_disconnect = on_disconnect
        self.tap = tap
        self.baud: int | None = None  # Ethernet: not paced
        self.out = OutQueue(out_limit)
        self.rx_bytes = 0
        self.connects = 0
        self.takeovers = 0
        self.connected = False
        self.peer: tuple[str, int] | None = None
        self._client: socket.socket | None = None
        self._listener: socket.socket | None = None
        self.port = port
        self._listen()

    # --- lifecycle -------------------------------------------------------------------------

    def _listen(self) -> None:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((self.host, self.port))
            s.listen(4)
            s.setblocking(False)
        except OSError:
            s.close()
            raise
        self._listener = s
        self.port = s.getsockname()[1]  # the one picked when 0 was asked for

    @property
    def path(self) -> str:
        """What a client is given: `tcp:HOST:PORT`."""
        return f"tcp:{self.host}:{self.port}"

    @property
    def slave_path(self) -> str:  # the pty's name for "what a client opens"
        return self.path

    @property
    def is_open(self) -> bool:
        return self._listener is not None

    def describe(self) -> dict:
        return {"url": self.path, "host": self.host, "port": self.port,
                "peer": f"{self.peer[0]}:{self.peer[1]}" if self.peer else None}

    def close(self) -> None:
        self._drop_client(None)
        if self._listener is not None:
            self._listener.close()
            self._listener = None

    def unplug(self, now: float) -> None:
        """Like pulling the cable and the power: the client is cut and connects are refused."""
        self._drop_client(now)
        if self._listener is not None:
            self._listener.close()
            self._listener = None

    def replug(self) -> None:
        if self._listener is None:
            self._listen()

    def __enter__(self) -> TcpPort:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- connection state ------------------------------------------------------------------

    def _drop_client(self, now: float | None) -> None:
        c, self._client = self._client, None
        self.out.clear()
        was = self.connected
        self.connected = False
        self.peer = None
        if c is not None:
            c.close()
        if was and now is not None and self.on_disconnect is not None:
            self.on_disconnect(now)

    def poll_connection(self, now: float) -> None:
        """A client hanging up, and a new one arriving (served per `second`)."""
        if self._client is not None:
            p = select.poll()
            p.register(self._client, select.POLLIN | _HUP)
            revents = 0
            for _fd, ev in p.poll(0):
                revents |= ev
            if revents & _HUP:
                self._read_available(now)  # its last bytes still count
                self._drop_client(now)
        if self._listener is None or (self._client is not None and self.second == "wait"):
            return
        while True:
            try:
                sock, addr = self._listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError as e:
                if e.errno in (errno.ECONNABORTED, errno.EMFILE, errno.ENFILE):
                    return
                raise
            if self._client is not None:
                self.takeovers += 1
                self._drop_client(now)
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._client = sock
            self.peer = addr[:2]
            self.connected = True
            self.connects += 1
            if self.on_connect is not None:
                self.on_connect(now)
            if self.second == "wait":
                return

    # --- data --------------------------------------------------------------------------------

    def _fileno(self) -> int | None:
        return self._client.fileno() if self._client is not None else None

    def _raw_write(self, chunk: bytes) -> int:
        assert self._client is not None
        return self._client.send(chunk)

    def _write_failed(self, now: float) -> None:
        self._drop_client(now)

    def _read_available(self, now: float) -> None:
        while self._client is not None:
            try:
                data = self._client.recv(65536)
            except (BlockingIOError, InterruptedError):
                return
            except (ConnectionResetError, TimeoutError, OSError):
                self._drop_client(now)
                return
            if not data:
                self._drop_client(now)  # orderly close
                return
            self._received(data, now)


"""Helpers for the transport tests: a device loop in a thread, a line-oriented socket client."""

from __future__ import annotations

import socket

from loop_thread import LoopThread as SharedLoopThread

from emulators.loop import EventLoop, SimClock
from emulators.scip.device import ScipDevice
from emulators.transports import attach


class LoopThread(SharedLoopThread):
    """The shared loop thread; conditions over sockets get a little longer by default."""

    def wait_for(self, cond, wall_s: float = 3.0) -> None:
        super().wait_for(cond, wall_s)


class Bench:
    """One scanner on a transport, served in realtime by a loop thread; close() ends both."""

    def __init__(self, model: str, link: str, **kw) -> None:
        self.clock = SimClock()
        self.loop = EventLoop(self.clock, mode="realtime")
        self.dev = ScipDevice(model, self.clock, link=None, **kw)
        attach(self.dev, link)
        self.loop.add(self.dev)
        self.runner = LoopThread(self.loop).start()

    @property
    def port(self):
        return self.dev.port

    def close(self) -> None:
        try:
            self.runner.stop()
        finally:
            self.dev.close()
            self.loop.close()


class LineSocket:
    """A TCP client that reads SCIP messages (up to an empty line)."""

    def __init__(self, host: str, port: int, timeout: float = 2.0) -> None:
        self.sock = socket.create_connection((host, port), timeout=timeout)
        self.buf = b""

    def send(self, data: bytes) -> None:
        self.sock.sendall(data)

    def read_message(self) -> bytes:
        while b"\n\n" not in self.buf:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise EOFError("connection closed")
            self.buf += chunk
        msg, _, self.buf = self.buf.partition(b"\n\n")
        return msg + b"\n\n"

    def command(self, cmd: bytes) -> bytes:
        """Send `cmd`, return its reply (messages before its echo, such as scans, skipped)."""
        self.send(cmd + b"\n")
        while True:
            msg = self.read_message()
            if msg.startswith(cmd + b"\n"):
                return msg

    def close(self) -> None:
        self.sock.close()

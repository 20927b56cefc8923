"""Helpers for the transport tests: a device loop in a thread, a line-oriented socket client."""

from __future__ import annotations

import queue
import socket
import threading
import time
from concurrent.futures import Future

from emulators.loop import EventLoop, SimClock
from emulators.scip.device import ScipDevice
from emulators.transports import attach


class LoopThread:
    """Runs `loop.run_once()` in a thread; `call(fn)` runs `fn` there between iterations."""

    def __init__(self, loop: EventLoop) -> None:
        self.loop = loop
        self._calls: queue.Queue = queue.Queue()
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> LoopThread:
        self.loop.resync_wall()
        self.thread.start()
        return self

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                while True:
                    try:
                        fn, fut = self._calls.get_nowait()
                    except queue.Empty:
                        break
                    try:
                        fut.set_result(fn())
                    except BaseException as e:  # handed to the caller
                        fut.set_exception(e)
                self.loop.run_once()
        except BaseException as e:  # the device crashed: the test fails at teardown
            self.error = e

    def call(self, fn, timeout: float = 2.0):
        assert self.error is None, f"loop died: {self.error!r}"
        fut: Future = Future()
        self._calls.put((fn, fut))
        return fut.result(timeout)

    def wait_for(self, cond, wall_s: float = 3.0) -> None:
        deadline = time.monotonic() + wall_s
        while not self.call(cond):
            assert time.monotonic() < deadline, "condition not reached"
            time.sleep(0.002)

    def stop(self) -> None:
        self._stop.set()
        self.thread.join(5)
        if self.error is not None:
            raise self.error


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

"""A device loop in a background thread, for tests that drive emulators in real time from the
test's own thread (SCIP clients, transports, stub links)."""

from __future__ import annotations

import queue
import threading
import time
from concurrent.futures import Future

from emulators.loop import EventLoop


class LoopThread:
    """Runs `loop.run_once()` in a thread. `call(fn)` runs `fn` in that thread between
    iterations (the device is not thread safe), and returns its result."""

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

    def wait_for(self, cond, wall_s: float = 2.0) -> None:
        """Wait until `cond()` (evaluated in the loop thread) holds."""
        deadline = time.monotonic() + wall_s
        while not self.call(cond):
            assert time.monotonic() < deadline, "condition not reached"
            time.sleep(0.001)

    def stop(self) -> None:
        self._stop.set()
        self.thread.join(5)
        if self.error is not None:
            raise self.error

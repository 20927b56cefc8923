"""Shared test machinery: the stub's loop in a thread, a pymavlink peer, a hang-proof MAVSDK runner.

MAVSDK 4.1.0 can block a C++ call forever (`failure.inject` while disconnected, docs/MAVLINK.md
4.7), and `asyncio.run` would then wait for that executor thread at shutdown. So every MAVSDK
coroutine runs on a private loop whose executor threads are daemons, under one `wait_for`; a
stuck call fails its test instead of hanging the suite.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import os
import queue
import socket
import threading
import time
from collections.abc import Awaitable, Callable
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from emulators.loop import EventLoop  # noqa: E402
from emulators.pixhawk import PixhawkStub  # noqa: E402


def free_udp_port() -> int:
    """A loopback UDP port nobody holds right now (a test must not assume 14550 is free)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class StubRunner:
    """Runs a stub's EventLoop in a daemon thread. `call` runs a function in that thread."""

    def __init__(self, stub: PixhawkStub, mode: str = "accelerated", speed: float = 4.0) -> None:
        self.stub = stub
        self.loop = EventLoop(mode=mode, speed=speed)
        stub.attach(self.loop)
        self._stop = False
        self._calls: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._run, daemon=True, name="pixhawk-stub")
        self.error: BaseException | None = None

    def _tick(self) -> bool:
        while not self._calls.empty():
            fn, box = self._calls.get_nowait()
            try:
                box.set_result(fn())
            except BaseException as e:  # noqa: BLE001 - handed back to the caller
                box.set_exception(e)
        return self._stop

    def _run(self) -> None:
        try:
            self.loop.run(stop=self._tick)
        except BaseException as e:  # noqa: BLE001 - reported by stop()
            self.error = e

    def call(self, fn: Callable[[], Any], timeout: float = 5.0) -> Any:
        box: concurrent.futures.Future = concurrent.futures.Future()
        self._calls.put((fn, box))
        return box.result(timeout)

    @property
    def now(self) -> float:
        return self.loop.clock.now

    def wait_sim(self, cond: Callable[[], bool], sim_s: float, hold_s: float = 0.0) -> bool:
        """Wait until `cond()` has held for `hold_s` simulated seconds, within `sim_s` of simulated
        time from now (a wall bound beside it only guards against a stalled loop)."""
        t_end = self.now + sim_s
        wall_end = time.monotonic() + sim_s / self.loop.speed + 10.0
        since: float | None = None
        while self.now < t_end and time.monotonic() < wall_end:
            if cond():
                since = self.now if since is None else since
                if self.now - since >= hold_s:
                    return True
            else:
                since = None
            time.sleep(0.005)
        return False

    def __enter__(self) -> StubRunner:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stop(self) -> None:
        self._stop = True
        self._thread.join(5.0)
        assert not self._thread.is_alive(), "stub loop did not stop"
        self.stub.close()
        self.loop.close()
        if self.error is not None:
            raise self.error


class _DaemonPool(concurrent.futures.ThreadPoolExecutor):
    """An executor whose every call gets its own daemon thread, so a call that never returns
    cannot block interpreter or loop shutdown."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> concurrent.futures.Future:
        fut: concurrent.futures.Future = concurrent.futures.Future()

        def work() -> None:
            if not fut.set_running_or_notify_cancel():
                return
            try:
                fut.set_result(fn(*args, **kwargs))
            except BaseException as e:  # noqa: BLE001
                fut.set_exception(e)

        threading.Thread(target=work, daemon=True, name="mavsdk-call").start()
        return fut

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        pass


def run_mavsdk(main: Callable[[], Awaitable[Any]], timeout_s: float = 40.0) -> Any:
    """Run one MAVSDK coroutine to completion, bounded in wall time."""
    loop = asyncio.new_event_loop()
    loop.set_default_executor(_DaemonPool())
    try:
        return loop.run_until_complete(asyncio.wait_for(main(), timeout_s))
    finally:
        try:
            loop.run_until_complete(asyncio.wait_for(loop.shutdown_asyncgens(), 5.0))
        except (TimeoutError, RuntimeError):
            pass
        loop.close()


async def bounded(aw: Awaitable[Any], timeout_s: float = 5.0) -> Any:
    return await asyncio.wait_for(aw, timeout_s)


async def first(agen: Any, pred: Callable[[Any], bool] = lambda _v: True,
                timeout_s: float = 5.0) -> Any:
    """The first value of an async generator (a MAVSDK subscription) that satisfies `pred`."""

    async def scan() -> Any:
        async for v in agen:
            if pred(v):
                return v
        return None

    try:
        return await asyncio.wait_for(scan(), timeout_s)
    finally:
        await agen.aclose()


def quiet_mavsdk() -> None:
    """Keep MAVSDK's Debug/Info lines off the test output."""
    from mavsdk import LogLevel, log_subscribe

    log_subscribe(lambda level, msg, file, line: level < LogLevel.WARN)


def set_command_timeout(mavsdk: Any, seconds: float) -> None:
    """MAVSDK's per-attempt command timeout (0.5 s default), only reachable through ctypes."""
    import ctypes

    lib = mavsdk._mavsdk._lib
    lib.mavsdk_set_timeout_s.argtypes = [ctypes.c_void_p, ctypes.c_double]
    lib.mavsdk_set_timeout_s(mavsdk._mavsdk._handle, seconds)


class MavPeer:
    """A pymavlink client on the stub's companion pty, the stub's loop stepped in lockstep from
    the test thread (deterministic, no sleeps)."""

    def __init__(self, stub: PixhawkStub, sysid: int = 245, compid: int = 190) -> None:
        from pymavlink import mavutil

        self.stub = stub
        self.loop = EventLoop(mode="lockstep")
        stub.attach(self.loop)
        path = next(lk.link.path for lk in stub.links if lk.kind == "companion")
        self.conn = mavutil.mavlink_connection(path, baud=921600, source_system=sysid,
                                               source_component=compid)
        self.mav = self.conn.mav
        self.rx: list[Any] = []

    @property
    def now(self) -> float:
        return self.loop.clock.now

    def write(self, data: bytes) -> None:
        self.conn.write(data)

    def send(self, msg: Any) -> None:
        self.conn.mav.send(msg)

    def drain(self) -> list[Any]:
        got = []
        while (m := self.conn.recv_match(blocking=False)) is not None:
            got.append(m)
        self.rx.extend(got)
        return got

    def run(self, sim_s: float, step: float = 0.01,
            each: Callable[[float], None] | None = None) -> list[Any]:
        """Advance simulated time by `sim_s`, calling `each(now)` every `step`; returns what
        arrived meanwhile."""
        got: list[Any] = []
        t_end = self.now + sim_s
        while self.now < t_end - 1e-9:
            if each is not None:
                each(self.now)
            self.loop.run(until=min(t_end, self.now + step))
            got.extend(self.drain())
        # Bytes the stub wrote in the last step may still be in flight through the pty.
        for _ in range(3):
            self.loop.run_once()
            got.extend(self.drain())
        return got

    def command(self, cmd: int, *params: float, timeout_s: float = 0.1,
                each: Callable[[float], None] | None = None) -> Any:
        """Send a COMMAND_LONG and return its COMMAND_ACK (None if none came within
        `timeout_s` of simulated time, during which `each` keeps running)."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(1, 1, cmd, 0, *p)
        got = self.run(timeout_s, step=0.025, each=each)
        acks = [m for m in got if m.get_type() == "COMMAND_ACK" and m.command == cmd]
        return acks[0] if acks else None

    def close(self) -> None:
        self.conn.close()
        self.stub.close()
        self.loop.close()

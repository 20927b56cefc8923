"""Writes at an absolute wall instant, and the emitter thread's standing with the machine.

`write_at(writes, deadline_ns, spin_ns)` sleeps to the deadline less `spin_ns`, spins the rest
and writes each (fd, bytes) in order; it returns each write's result (bytes written, or -errno)
and the clock (`time.monotonic_ns`) as the last returned. The native helper
(`pace_write.c`, built by `make venv` into `_pace_write.so` beside this file) does it without
Python's interpreter lock; without it the same is done in Python, where a thread that wakes on
time may still wait for the lock (`NATIVE` says which is in use).

`prepare_thread(priority, ask)` shortens the calling thread's timer slack and, where the machine
permits it and `ask` is "fifo", puts it in the SCHED_FIFO class; it says what it got.
"""

from __future__ import annotations

import ctypes
import os
import time
from collections.abc import Sequence
from pathlib import Path

LIBRARY = Path(__file__).with_name("_pace_write.so")
_PR_SET_TIMERSLACK = 29  # prctl(2): the calling thread's timer slack, ns (Linux default 50 us)

Writes = Sequence[tuple[int, bytes]]


def _load() -> ctypes._CFuncPtr | None:
    try:
        fn = ctypes.CDLL(str(LIBRARY)).pace_write
    except OSError:
        return None
    fn.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_char_p),
                   ctypes.POINTER(ctypes.c_long), ctypes.POINTER(ctypes.c_long), ctypes.c_int64,
                   ctypes.c_int64, ctypes.POINTER(ctypes.c_int64)]
    fn.restype = None
    return fn


_native = _load()
NATIVE = _native is not None


def write_at(writes: Writes, deadline_ns: int, spin_ns: int) -> tuple[list[int], int]:
    if _native is None:
        return _write_at_python(writes, deadline_ns, spin_ns)
    n = len(writes)
    fds = (ctypes.c_int * n)(*(fd for fd, _ in writes))
    bufs = (ctypes.c_char_p * n)(*(data for _, data in writes))
    lens = (ctypes.c_long * n)(*(len(data) for _, data in writes))
    results = (ctypes.c_long * n)()
    done = ctypes.c_int64()
    # Everything is allocated before the call; inside it nothing is, and the lock is released.
    _native(n, fds, bufs, lens, results, deadline_ns, spin_ns, ctypes.byref(done))
    return list(results), done.value


def _write_at_python(writes: Writes, deadline_ns: int, spin_ns: int) -> tuple[list[int], int]:
    wait = (deadline_ns - spin_ns - time.monotonic_ns()) / 1e9
    if wait > 0:
        time.sleep(wait)
    while time.monotonic_ns() < deadline_ns:
        pass
    results = []
    for fd, data in writes:
        try:
            results.append(os.write(fd, data))
        except OSError as e:
            results.append(-(e.errno or 0))
    return results, time.monotonic_ns()


def prepare_thread(priority: int, ask: str) -> str:
    """Fine timer slack for the calling thread, and SCHED_FIFO at `priority` where permitted
    (root, CAP_SYS_NICE or an RLIMIT_RTPRIO) and `ask` is "fifo". Returns the scheduling it runs
    with: "SCHED_FIFO n" or "normal"."""
    try:
        ctypes.CDLL(None).prctl(_PR_SET_TIMERSLACK, 1000, 0, 0, 0)
    except (OSError, AttributeError):
        pass
    if ask == "fifo" and hasattr(os, "SCHED_FIFO"):
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))  # 0: this thread
            return f"SCHED_FIFO {priority}"
        except OSError:
            pass
    return "normal"


def normal_thread() -> None:
    """The calling thread back in the normal class (after `prepare_thread`)."""
    if hasattr(os, "SCHED_OTHER"):
        try:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except OSError:
            pass

"""Whether a navigator the harness started has taken in every byte written to it and waits for
more: what lockstep holds time for while the horizontal scanner is silent (`devices.GapHolds`,
docs/CONTRACT.md "Lockstep").

Settled means, read from /proc and from the ptys themselves (Linux):

- every thread of every process in the navigator's tree sleeps (state S) at two looks, and none
  ran between them (its run time in /proc/TID/schedstat did not move): it is blocked, and only
  new input (or its own timer) wakes it;
- between those looks, every pty it holds has nothing left to read either way: what the harness
  wrote, it has read; what it wrote, the harness has read. Each end is polled before it is
  measured, because a write reaches the other end of a pty through a kernel worker, later.

The navigator's end of a pty is reached with pidfd_getfd(2) (a parent may), or by opening the
slave when that is refused (a port in exclusive mode refuses that to anyone but root); the copy
is closed at once, so a navigator that closes its port is still seen to hang up. A port whose far
end cannot be reached (no /proc, a navigator in a container holding none of the ptys) raises
`Unobservable`: the caller then runs without these holds and says why.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import os
import select
import struct
import termios
from collections.abc import Iterator, Sequence
from pathlib import Path

from emulators.pty import PtyPort

PROC = Path("/proc")
SYS_PIDFD_GETFD = 438  # the same number on every architecture (a syscall added after 5.1)
DEAD = {"Z", "X", "x"}
_libc = ctypes.CDLL(None, use_errno=True)


class Unobservable(Exception):
    """The navigator's side of a device cannot be looked at; the message says which and why."""


def _unread(fd: int) -> int:
    """Bytes waiting to be read on `fd`, after letting the tty deliver what is in flight."""
    p = select.poll()
    p.register(fd, select.POLLIN)
    p.poll(0)  # n_tty's poll flushes the pty's pending buffer work before it answers
    return struct.unpack("i", fcntl.ioctl(fd, termios.FIONREAD, b"\0\0\0\0"))[0]


class NavigatorTree:
    """The processes started from one pid (the navigator and anything it started)."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self._pidfds: dict[int, int] = {}
        self._holders: dict[str, tuple[int, int]] = {}  # slave path -> (pid, fd)

    def close(self) -> None:
        for fd in self._pidfds.values():
            with contextlib.suppress(OSError):
                os.close(fd)
        self._pidfds.clear()

    # --- processes -----------------------------------------------------------------------------

    def _pids(self) -> Iterator[int]:
        todo, seen = [self.pid], set()
        while todo:
            pid = todo.pop()
            if pid in seen:
                continue
            seen.add(pid)
            yield pid
            with contextlib.suppress(OSError):
                for task in os.listdir(PROC / str(pid) / "task"):
                    text = (PROC / str(pid) / "task" / task / "children").read_text()
                    todo.extend(int(c) for c in text.split())

    def _tasks(self) -> Iterator[Path]:
        for pid in self._pids():
            with contextlib.suppress(OSError):
                for task in os.listdir(PROC / str(pid) / "task"):
                    yield PROC / str(pid) / "task" / task

    def asleep(self) -> dict[str, int] | None:
        """Run time (ns) per live thread, all asleep; None while any of them is not."""
        out: dict[str, int] = {}
        for task in self._tasks():
            try:
                state = (task / "stat").read_text().rpartition(")")[2].split()[0]
                if state in DEAD:
                    continue
                if state != "S":
                    return None
                out[str(task)] = int((task / "schedstat").read_text().split()[0])
            except (OSError, IndexError, ValueError):
                continue  # the thread ended while we looked
        return out

    # --- its ends of the ptys ------------------------------------------------------------------

    def _holder(self, slave: str) -> tuple[int, int] | None:
        known = self._holders.get(slave)
        if known is not None:
            with contextlib.suppress(OSError):
                if os.readlink(PROC / str(known[0]) / "fd" / str(known[1])) == slave:
                    return known
        for pid in self._pids():
            with contextlib.suppress(OSError):
                for fd in os.listdir(PROC / str(pid) / "fd"):
                    with contextlib.suppress(OSError):
                        if os.readlink(PROC / str(pid) / "fd" / fd) == slave:
                            self._holders[slave] = (pid, int(fd))
                            return pid, int(fd)
        self._holders.pop(slave, None)
        return None

    def _far_end(self, slave: str) -> int | None:
        """A descriptor of the navigator's end of `slave` (to close at once); None when no
        process of the tree holds it now (it closed its port: nothing is waiting there)."""
        holder = self._holder(slave)
        if holder is None:
            return None
        pid, fd = holder
        try:
            pidfd = self._pidfds.get(pid)
            if pidfd is None:
                pidfd = self._pidfds[pid] = os.pidfd_open(pid)
            got = _libc.syscall(SYS_PIDFD_GETFD, pidfd, fd, 0)
            if got >= 0:
                return got
            refused = ctypes.get_errno()
        except OSError as e:
            refused = e.errno or errno.EPERM
        try:
            return os.open(slave, os.O_RDONLY | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as e:
            raise Unobservable(f"{slave}: pidfd_getfd: {os.strerror(refused)}; open: "
                               f"{e.strerror}") from None

    def drained(self, port: PtyPort) -> bool:
        """Nothing of `port` is left to read at either end, nor queued to be written."""
        master = port.master_fd
        if master is None or not port.connected:
            return True
        if port.queued_bytes or _unread(master):
            return False
        return self.delivered(port)

    def delivered(self, port: PtyPort) -> bool:
        """The navigator's end of `port` has nothing left to read (or it holds that end no
        more): every byte the harness wrote has reached it. Looked at on a port being unplugged,
        whose master stays open for this."""
        if port.master_fd is None:
            return True
        far = self._far_end(port.slave_path)
        if far is None:
            return True
        try:
            return _unread(far) == 0
        finally:
            os.close(far)

    def settled(self, ports: Sequence[PtyPort]) -> bool:
        """Asleep, every port drained, and still asleep without having run meanwhile."""
        before = self.asleep()
        if before is None:
            return False
        if not all(self.drained(p) for p in ports):
            return False
        return self.asleep() == before

    def check(self, ports: Sequence[PtyPort]) -> None:
        """Raise `Unobservable` unless the tree holds every connected port where we can see it."""
        if not (PROC / str(self.pid)).exists():
            return
        for port in ports:
            if port.connected and port.master_fd is not None:
                if self._holder(port.slave_path) is None:
                    raise Unobservable(f"no process started by the harness holds {port.slave_path}")
                far = self._far_end(port.slave_path)
                if far is not None:
                    os.close(far)

"""Clean-up checked after every test: a test fails if it leaves a child process, a `hil-*`
temporary directory, an open pseudo-terminal or an open socket behind (as ArduPilot's autotest
checks after each of its tests). What a test starts, it ends."""

from __future__ import annotations

import gc
import os
import shutil
import tempfile
import time
from pathlib import Path

import pytest

# Each test session (each xdist worker too) gets its own temporary directory, inherited by the
# processes its tests start, so what another session on this machine leaves is never taken for
# this one's leak.
_SESSION_TMP = tempfile.mkdtemp(prefix="pytest-hil-")
os.environ["TMPDIR"] = _SESSION_TMP
tempfile.tempdir = _SESSION_TMP


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    shutil.rmtree(_SESSION_TMP, ignore_errors=True)

# A process or descriptor may take a moment to go after its owner closed it (a child reaped by
# its parent, a socket's fd closed by a finalizer): how long the check waits before it fails.
SETTLE_S = float(os.environ.get("HIL_LEFTOVER_SETTLE_S", "5"))


def _descendants(pid: int) -> set[int]:
    """Live (not zombie) processes below `pid`."""
    out: set[int] = set()
    todo = [pid]
    while todo:
        p = todo.pop()
        try:
            tids = os.listdir(f"/proc/{p}/task")
        except FileNotFoundError:
            continue
        for tid in tids:
            try:
                kids = Path(f"/proc/{p}/task/{tid}/children").read_text().split()
            except (FileNotFoundError, ProcessLookupError):
                continue
            for k in map(int, kids):
                if k not in out and _alive(k):
                    out.add(k)
                    todo.append(k)
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return False
    return stat.rpartition(")")[2].split()[0] != "Z"


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
    except (FileNotFoundError, ProcessLookupError):
        return "?"


def _fds() -> dict[str, str]:
    """This process's descriptors that a test could leak: ptys and sockets (fd -> target)."""
    out = {}
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target == "/dev/ptmx" or target.startswith(("/dev/pts/", "socket:")):
            out[fd] = target
    return out


def _hil_dirs() -> set[str]:
    tmp = Path(tempfile.gettempdir())
    return {p.name for p in tmp.glob("hil-*")}


def _leftovers(before: dict) -> list[str]:
    gc.collect()  # what only a finalizer still holds is closed now
    found = []
    kids = _descendants(os.getpid()) - before["kids"]
    found += [f"child process {k}: {_cmdline(k)}" for k in sorted(kids)]
    fds = {fd: t for fd, t in _fds().items() if before["fds"].get(fd) != t}
    found += [f"open descriptor {fd} -> {t}" for fd, t in sorted(fds.items())]
    found += [f"temporary directory {tempfile.gettempdir()}/{d}" for d in sorted(_hil_dirs() - before["dirs"])]
    return found


@pytest.fixture(autouse=True)
def no_leftovers(request: pytest.FixtureRequest):
    before = {"kids": _descendants(os.getpid()), "fds": _fds(), "dirs": _hil_dirs()}
    yield
    deadline = time.monotonic() + SETTLE_S
    while (found := _leftovers(before)) and time.monotonic() < deadline:
        time.sleep(0.05)
    if found:
        pytest.fail(f"{request.node.nodeid} left behind: " + "; ".join(found), pytrace=False)

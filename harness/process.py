"""The navigator under test as a child process: started from a command template in its own
process group, its output kept in files, always ended (the whole group) when the run ends.

On Linux the navigator also gets SIGKILL the moment the process that started it dies, however
it dies (`die_with_parent`): a battery's worker killed outright leaves no navigator flying on,
holding its serial devices. The group kill covers what the navigator started itself.
"""

from __future__ import annotations

import ctypes
import os
import shlex
import shutil
import signal
import subprocess
import sys
from collections.abc import Callable, Mapping
from pathlib import Path

PLACEHOLDERS = ("lidar_h", "lidar_v", "mavlink", "mission", "alpha", "rate", "estimate_only",
                "workdir")


PR_SET_PDEATHSIG = 1  # prctl(2)
_LIBC = ctypes.CDLL(None, use_errno=True) if sys.platform == "linux" else None


def die_with_parent(sig: int, parent: int) -> None:
    """This process gets `sig` when its parent (the thread that started it) dies; if `parent`
    is already gone, it raises ChildProcessError at once (the signal would never come)."""
    if _LIBC is not None and _LIBC.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG)")
    if os.getppid() != parent:
        raise ChildProcessError(f"parent {parent} ended before this process was set up")


def _killed_with(parent: int) -> Callable[[], None]:
    # Runs in the child between fork and exec: nothing but a system call and a pid check.
    return lambda: die_with_parent(signal.SIGKILL, parent)


class NavigatorError(Exception):
    """The navigator could not be started or ended badly; the message says how."""


def expand(template: str, values: Mapping[str, str]) -> list[str]:
    """Split a command template like a shell and fill its `{placeholders}`."""
    try:
        words = shlex.split(template)
    except ValueError as e:
        raise NavigatorError(f"navigator command {template!r}: {e}") from None
    out = []
    for w in words:
        try:
            out.append(w.format_map(dict(values)))
        except (KeyError, IndexError, ValueError) as e:
            raise NavigatorError(
                f"navigator command {template!r}: unknown placeholder {e}; "
                f"expected {', '.join('{' + p + '}' for p in PLACEHOLDERS)}"
            ) from None
    if not out:
        raise NavigatorError("navigator command is empty")
    return out


class NavProcess:
    def __init__(self, argv: list[str], env: Mapping[str, str], workdir: Path) -> None:
        self.argv = argv
        self.env = dict(env)
        self.workdir = workdir
        self.stdout_path = workdir / "nav.stdout"
        self.stderr_path = workdir / "nav.stderr"
        self._p: subprocess.Popen[bytes] | None = None

    @property
    def command_line(self) -> str:
        return shlex.join(self.argv)

    def start(self) -> None:
        exe = self.argv[0]
        found = shutil.which(exe) if os.sep not in exe else (exe if os.path.exists(exe) else None)
        if found is None:
            raise NavigatorError(f"navigator not found: {exe} (command: {self.command_line})")
        if not os.access(found, os.X_OK):
            raise NavigatorError(f"navigator not executable: {found} (command: {self.command_line})")
        env = {**os.environ, **self.env}
        with open(self.stdout_path, "wb") as out, open(self.stderr_path, "wb") as err:
            try:
                self._p = subprocess.Popen(
                    self.argv,
                    stdin=subprocess.DEVNULL,
                    stdout=out,
                    stderr=err,
                    env=env,
                    cwd=self.workdir,
                    start_new_session=True,  # its own process group: we end all of it
                    preexec_fn=_killed_with(os.getpid()),
                )
            except OSError as e:
                raise NavigatorError(f"navigator failed to start: {e} (command: {self.command_line})") from None

    @property
    def pid(self) -> int | None:
        return self._p.pid if self._p is not None else None

    def poll(self) -> int | None:
        return self._p.poll() if self._p is not None else None

    def stop(self, grace_s: float = 3.0) -> int | None:
        """End the navigator and everything it started: SIGTERM to the group, then SIGKILL."""
        if self._p is None:
            return None
        if self._p.poll() is None:
            self._signal(signal.SIGTERM)
            try:
                self._p.wait(grace_s)
            except subprocess.TimeoutExpired:
                self._signal(signal.SIGKILL)
                self._p.wait()
        # Children it left behind in its group are ended too.
        self._signal(signal.SIGKILL)
        return self._p.returncode

    def _signal(self, sig: int) -> None:
        assert self._p is not None
        try:
            os.killpg(self._p.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def group_alive(self) -> bool:
        """Whether any process of the navigator's group still exists."""
        if self._p is None:
            return False
        try:
            os.killpg(self._p.pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True

    def stderr_tail(self, lines: int = 15) -> str:
        try:
            text = self.stderr_path.read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.rstrip().splitlines()[-lines:])

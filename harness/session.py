"""One navigator against one bench of emulated devices, from start to a typed end.

A session owns what every way of running a navigator shares: the link directory the devices'
ptys live in, the command template's values and the `HIL_*` environment built from them
(docs/CONTRACT.md), the navigator's process group, and one drive loop with the shared stall,
open-timeout and exit rules. A bench (the scenario rig, the log replay rig) owns the devices and
says when its own kind of run is over. Whatever happens, `close` ends the navigator's group,
closes the bench and removes the links.
"""

from __future__ import annotations

import contextlib
import enum
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from emulators.loop import EventLoop
from harness import interrupt
from harness.process import NavProcess, expand
from harness.quiescence import NavigatorTree

# Sim seconds the navigator gets after landing and disarming to exit on its own.
EXIT_GRACE_S = 5.0
# Sim seconds an attached navigator's last messages get after landing and disarming.
ATTACHED_SETTLE_S = 1.0
# Lockstep, after the navigator has exited: iterations in one hold (the one it was set in, then
# two that look at the navigator's devices: its last bytes, its hang-up seen twice); the simulated
# seconds, and iterations, after which the run ends anyway when no hold comes.
HELD_LOOKS = 3
EXIT_TAIL_S = 1.0
EXIT_TAIL_ITERATIONS = 5000
# Consecutive lockstep stalls after which the navigator counts as not answering.
MAX_CONSECUTIVE_STALLS = 3
# Wall seconds a navigator gets to open its devices.
OPEN_TIMEOUT_S = 20.0
# Wall seconds a navigator gets to end after SIGTERM before SIGKILL: after a run, and after
# Ctrl-C (someone is waiting for the prompt).
STOP_GRACE_S = 3.0
INTERRUPTED_STOP_GRACE_S = 1.0


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """Ctrl-C and SIGTERM wait while a run's evidence is written and its recording finalized:
    one that arrives meanwhile is delivered (as KeyboardInterrupt) once the files are whole."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class EndKind(enum.Enum):
    """Why a run ended. Decisions are made on the kind; the text is for people."""

    MISSION_COMPLETE = "mission_complete"  # flew, landed, disarmed, exited 0
    ESTIMATE_ONLY_DONE = "estimate_only_done"  # the harness flew the mission; nothing to wait for
    END_OF_LOG = "end_of_log"  # a log replay ran out of recorded scans
    NAV_EXITED = "nav_exited"  # the navigator ended on its own, before the mission was done
    CRASH = "crash"
    TIME_LIMIT = "time_limit"
    NOT_ANSWERING = "not_answering"  # lockstep stalls in a row
    NEVER_OPENED = "never_opened"  # it never opened a device
    DID_NOT_EXIT = "did_not_exit"  # landed and disarmed, but still running
    START_FAILED = "start_failed"
    INTERRUPTED = "interrupted"
    NOT_STARTED = "not_started"


@dataclass(frozen=True)
class End:
    kind: EndKind
    text: str
    exit_status: int | None = None  # the navigator's, when it ended on its own

    def __str__(self) -> str:
        return self.text

    @property
    def nav_exited(self) -> bool:
        """The navigator ended on its own (so its exit status is judged)."""
        return self.kind in (EndKind.MISSION_COMPLETE, EndKind.NAV_EXITED)

    @property
    def navigator_silent(self) -> bool:
        return self.kind in (EndKind.NOT_ANSWERING, EndKind.NEVER_OPENED)

    @staticmethod
    def crash(what: str, t: float) -> End:
        return End(EndKind.CRASH, f"crash: {what} at t={t:.2f}s")

    @staticmethod
    def time_limit(limit_s: float) -> End:
        return End(EndKind.TIME_LIMIT, f"time limit {limit_s:g} s reached")

    @staticmethod
    def exited(status: int, mission_done: bool) -> End:
        if status == 0 and mission_done:
            return End(EndKind.MISSION_COMPLETE, "mission complete, navigator exited 0", status)
        return End(EndKind.NAV_EXITED, f"navigator exited with status {status}", status)


NOT_STARTED = End(EndKind.NOT_STARTED, "not started")
INTERRUPTED = End(EndKind.INTERRUPTED, "interrupted")
END_OF_LOG = End(EndKind.END_OF_LOG, "end of log")
ESTIMATE_ONLY_DONE = End(EndKind.ESTIMATE_ONLY_DONE,
                         "mission complete (estimate only: the harness flew, the navigator localized)")
DID_NOT_EXIT = End(EndKind.DID_NOT_EXIT, "mission complete, navigator did not exit")
ATTACHED_DONE = End(EndKind.MISSION_COMPLETE,
                    "mission complete (attached navigator: its exit is not seen)")


class Bench(Protocol):
    """What the drive loop needs from a bench of devices."""

    loop: EventLoop

    def gate(self) -> None:
        """Lockstep: hold simulated time while the navigator sets up its devices."""

    def settle_with(self, tree: NavigatorTree | None, why_not: str = "") -> None:
        """Lockstep: the navigator's processes, to hold time for while its scans are silent
        (None, and why, when they cannot be looked at)."""

    def answers(self) -> int:
        """Estimates received so far."""

    def navigator_connected(self) -> bool:
        """Whether the navigator has opened any device."""

    def mission_done(self) -> bool:
        """The mission is over (the navigator should now exit on its own)."""

    def ended(self, now: float) -> End | None:
        """An end of the bench's own kind (a crash, the time limit, the end of a log)."""

    def progress(self) -> str:
        """One line for the progress display of realtime runs."""

    def close(self) -> None: ...


class ExternalNavigator:
    """A navigator the harness did not start (`hil run --attach`: it runs on the onboard
    computer, on the other end of real links): no process, no group, no exit to see."""

    command_line = "(attached: started outside the harness)"
    pid = None

    def __init__(self, workdir: Path) -> None:
        self.stderr_path = workdir / "nav.stderr"  # never written: its output is elsewhere

    def poll(self) -> int | None:
        return None

    def stop(self, grace_s: float = 0.0) -> int | None:
        return None

    def stderr_tail(self, lines: int = 15) -> str:
        return ""


class Session:
    """The link directory, the navigator's process and its end, for one run."""

    def __init__(self, workdir: Path, link_prefix: str = "hil-") -> None:
        self.workdir = workdir
        self.link_dir = Path(tempfile.mkdtemp(prefix=link_prefix))
        self.values: dict[str, str] = {}
        self.nav: NavProcess | ExternalNavigator | None = None
        self.tree: NavigatorTree | None = None
        self.open_timeout_s = OPEN_TIMEOUT_S
        self._closed = False

    @property
    def external(self) -> bool:
        return isinstance(self.nav, ExternalNavigator)

    def attach(self, values: Mapping[str, str], open_timeout_s: float = OPEN_TIMEOUT_S,
               ) -> ExternalNavigator:
        """Drive a navigator started elsewhere: it must open a device within `open_timeout_s`
        of wall time; the run ends when the mission does (its exit cannot be seen)."""
        self.values = {**values, "workdir": str(self.workdir)}
        self.open_timeout_s = open_timeout_s
        self.nav = ExternalNavigator(self.workdir)
        return self.nav

    @staticmethod
    def environment(values: Mapping[str, str]) -> dict[str, str]:
        """The `HIL_*` variables the contract promises beside the template's placeholders."""
        return {f"HIL_{k.upper()}": v for k, v in values.items()}

    def start(self, template: str, values: Mapping[str, str], wrapper: Sequence[str] = ()) -> NavProcess:
        """Start the navigator from `template` with the bench's `values` (`workdir` is added);
        raises NavigatorError with a one-line reason if it cannot start."""
        self.values = {**values, "workdir": str(self.workdir)}
        self.nav = NavProcess(list(wrapper) + expand(template, self.values),
                              self.environment(self.values), self.workdir)
        self.nav.start()
        return self.nav

    def drive(self, bench: Bench, quiet: bool = True) -> End:
        """Run the bench's clock until the navigator exits, goes silent, never opens its devices,
        or the bench or the mission ends."""
        assert self.nav is not None, "start the navigator first"
        nav, loop = self.nav, bench.loop
        answers_seen = bench.answers()
        if isinstance(nav, NavProcess) and nav.pid is not None:
            self.tree = self.tree or NavigatorTree(nav.pid)
            bench.settle_with(self.tree)
        else:
            bench.settle_with(None, "an attached navigator: its processes are not ours to look at")
        with interrupt.driving():
            return self._drive(bench, quiet, nav, loop, answers_seen)

    def _drive(self, bench: Bench, quiet: bool, nav: NavProcess, loop: EventLoop,
               answers_seen: int) -> End:
        done_at: float | None = None
        wall_start = time.monotonic()
        last_progress = 0.0
        consecutive_stalls = 0
        stalls_seen = 0
        while True:
            if interrupt.requested():
                return INTERRUPTED
            bench.gate()
            loop.run_once()
            now = loop.clock.now
            code = nav.poll()
            if code is not None:
                self._last_words(loop)
                return End.exited(code, done_at is not None or bench.mission_done())
            end = bench.ended(now)
            if end is not None:
                return end
            if loop.stats.stalls > stalls_seen:
                consecutive_stalls += loop.stats.stalls - stalls_seen
                stalls_seen = loop.stats.stalls
                if consecutive_stalls >= MAX_CONSECUTIVE_STALLS:
                    return End(EndKind.NOT_ANSWERING, f"navigator not answering: "
                               f"{consecutive_stalls} lockstep stalls in a row")
            elif bench.answers() != answers_seen:
                answers_seen = bench.answers()
                consecutive_stalls = 0
            if not bench.navigator_connected() and time.monotonic() - wall_start > self.open_timeout_s:
                return End(EndKind.NEVER_OPENED,
                           f"navigator never opened its devices within {self.open_timeout_s:g} s")
            if done_at is None and bench.mission_done():
                done_at = now
            if done_at is not None and self.external and now - done_at > ATTACHED_SETTLE_S:
                return ATTACHED_DONE
            if done_at is not None and now - done_at > EXIT_GRACE_S:
                return DID_NOT_EXIT
            if not quiet and loop.mode != "lockstep" and time.monotonic() - last_progress > 1.0:
                last_progress = time.monotonic()
                print(f"\r  t={now:6.1f}s  {bench.progress()}", end="", file=sys.stderr, flush=True)

    @staticmethod
    def _last_words(loop: EventLoop) -> None:
        """The navigator has exited: take in what it wrote last. In lockstep the run ends at a
        hold its bytes leave standing (the scan after its last answer, or the silence it left
        unanswered), where its last bytes and its hang-up are taken in (emulators/hangups.py): an
        instant its data set, however far the loop had got when the exit was seen. Without
        such a hold (lockstep's holds off during a silence) it ends EXIT_TAIL_S later, or
        after EXIT_TAIL_ITERATIONS if nothing is due."""
        if not loop.read_only_while_held:
            for _ in range(3):
                loop.run_once()
            return
        give_up = loop.clock.now + EXIT_TAIL_S
        held, hold = 0, None
        for _ in range(EXIT_TAIL_ITERATIONS):
            if held >= HELD_LOOKS or loop.clock.now >= give_up:
                return
            loop.run_once()
            # Iterations in a row that end in one and the same hold (a new one is counted).
            now_in = (loop.stats.holds, loop.clock.now) if loop.holding else None
            held = 0 if now_in is None else held + 1 if now_in == hold else 1
            hold = now_in

    def close(self, bench: Bench | None = None, interrupted: bool = False) -> int | None:
        """End the navigator's whole group, close the bench, remove the links; the navigator's
        exit status (None if it never started). Safe to call twice."""
        grace = INTERRUPTED_STOP_GRACE_S if interrupted else STOP_GRACE_S
        status = self.nav.stop(grace) if self.nav is not None else None
        if self.tree is not None:
            self.tree.close()
        if self._closed:
            return status
        self._closed = True
        try:
            if bench is not None:
                bench.close()
        finally:
            shutil.rmtree(self.link_dir, ignore_errors=True)
        return status

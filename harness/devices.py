"""The devices every bench shares: the two scanners on their ptys, the gate that holds lockstep
time while a navigator sets them up, the holds that take in what it sends while the
horizontal scanner is silent, and the hold before a port a fault unplugs closes.

The vertical scanner is added to the loop before the horizontal one: at a shared instant its
scan is written first, so when the navigator has a horizontal scan complete, everything older is
there too.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from emulators.loop import EventLoop, SimClock
from emulators.pixhawk.stub import PixhawkStub
from emulators.pty import PtyPort
from emulators.scip.device import Revolutions, ScanHook, ScipDevice
from emulators.scip.models import ScannerModel
from emulators.scip.room import RangeSource
from emulators.transports import attach, parse_link
from harness.quiescence import DEAD, PROC, NavigatorTree, Unobservable

# Wall seconds the lockstep start waits for a navigator to open the vertical scanner.
VERTICAL_GRACE_S = 3.0
# The horizontal scanner counts as silent once this many of its scan intervals have passed
# without a scan the navigator owes an answer to.
SILENT_AFTER_INTERVALS = 1.5
# Wall seconds between looks at whether the navigator has settled (harness/quiescence.py).
SETTLE_POLL_S = 0.0003
LINK_FILES = {"lidar_h": "ttyACM0", "lidar_v": "ttyACM1", "mavlink": "ttyS1"}


@dataclass(frozen=True)
class ScannerSpec:
    model: ScannerModel | str
    source: RangeSource
    on_scan_written: ScanHook | None = None
    seed: int = 0
    timer_start_ms: int = 0  # its millisecond timer at power-up (scenario [devices.*])
    revolutions: Revolutions | None = None  # a recording's spacing of scans (emulators/scip/device.py)


def scanner_pair(loop: EventLoop, clock: SimClock, link_dir: Path, h: ScannerSpec, v: ScannerSpec,
                 instant: bool, links: Mapping[str, str | None] | None = None,
                 ) -> tuple[ScipDevice, ScipDevice]:
    """The horizontal and vertical scanners at `link_dir`'s stable paths, on `loop`; a scanner
    named in `links` is served on that transport instead (emulators/transports)."""
    devs = {}
    for name, spec in (("lidar_h", h), ("lidar_v", v)):
        link = (links or {}).get(name)
        where = parse_link(link) if link is not None else None
        on_pty = where is None or where.kind == "pty"
        path = Path(where.target) if where is not None and on_pty and where.target else link_dir / LINK_FILES[name]
        devs[name] = ScipDevice(spec.model, clock, link=path if on_pty else None, source=spec.source,
                                seed=spec.seed, on_scan_written=spec.on_scan_written, instant=instant,
                                time_offset_ms=spec.timer_start_ms, revolutions=spec.revolutions)
        if not on_pty:
            attach(devs[name], str(link))
    loop.add(devs["lidar_v"])
    loop.add(devs["lidar_h"])
    return devs["lidar_h"], devs["lidar_v"]


class DeviceGate:
    """Whether the navigator has its devices running: both streams and the autopilot link. A
    navigator that has not opened the vertical scanner within VERTICAL_GRACE_S of wall time is
    taken not to use it (only its start then depends on this machine's speed). A vertical
    scanner back after an unplug is waited for only once the navigator has opened it again:
    it may reopen it at a horizontal frame (orthonav does), which cannot come while time holds;
    the horizontal one is waited for until it streams again."""

    def __init__(self, loop: EventLoop, lidar_h: ScipDevice, lidar_v: ScipDevice, stub: PixhawkStub,
                 timeout_s: float, wall: Callable[[], float] = time.monotonic) -> None:
        self.loop = loop
        self.lidar_h, self.lidar_v, self.stub = lidar_h, lidar_v, stub
        self.timeout_s = timeout_s
        self._wall = wall
        self._wall0: float | None = None

    def _scanner_ready(self, dev: ScipDevice, required: bool | None, awaits_reopen: bool) -> bool:
        """`required` None: the vertical scanner's, required within its grace (the wall clock is
        read only here, at the end: every instant of a lockstep batch asks `ready()`)."""
        if dev.streaming or not dev.port.is_open:
            return True  # streaming, or unplugged by a fault (its time must run)
        if dev.error_code is not None or dev.stalled_until > dev.clock.now:
            return True  # a fault keeps it from streaming; holding time would never end it
        if dev.port.plugs > 1 and dev.port.connects_this_plug == 0:
            return not awaits_reopen  # back after an unplug, not opened again yet
        if required is None:
            required = self._wall() - self._wall0 < VERTICAL_GRACE_S
        return not required and dev.port.connects == 0

    def ready(self) -> bool:
        if self._wall0 is None:
            self._wall0 = self._wall()
        return (self._scanner_ready(self.lidar_h, True, True)
                and self._scanner_ready(self.lidar_v, None, False)
                and self.stub.links[0].link.port.connected)

    def ready_until(self) -> float:
        """A simulated time before which `ready()`, true now, stays true while no byte is read
        and no scanner event runs: a scanner's stall, which counts as ready, may end."""
        out = math.inf
        for dev in (self.lidar_h, self.lidar_v):
            if dev.stalled_until > dev.clock.now:
                out = min(out, dev.stalled_until)
        return out

    def hold_until_ready(self) -> None:
        """Lockstep: while the navigator sets up (or re-opens) a device, simulated time waits for
        it, so a run does not depend on how fast the navigator starts on this machine."""
        if self.loop.mode == "lockstep" and not self.loop.holding and not self.ready():
            self.loop.hold(self.ready, self.timeout_s, "navigator setting up its devices")

    def navigator_connected(self) -> bool:
        return self.lidar_h.port.connects > 0 or self.stub.links[0].link.port.connects > 0


class GapHolds:
    """Lockstep while the horizontal scanner is silent (a gap, a stall, a pulled cable): after
    every iteration that wrote to the navigator, simulated time holds until the navigator has
    taken it all in and waits for more (`quiescence.NavigatorTree.settled`), so what it sends
    meanwhile (setpoints, a dead-reckoned estimate, a landing) reaches the autopilot at the
    instant it answers, as between scans. Only for a navigator the harness started and can
    look at; otherwise, or after one such hold stalls (a navigator that never blocks on its
    devices), it is off for the run and `note` says why: what the navigator sends during a
    silence then waits for the next scan's hold (docs/CONTRACT.md "Lockstep")."""

    def __init__(self, loop: EventLoop, lidar_h: ScipDevice, ports: list[PtyPort], timeout_s: float,
                 note: Callable[[float, str], None], ready: Callable[[], bool] = lambda: True) -> None:
        self.loop, self.lidar_h, self.ports = loop, lidar_h, ports
        # Whether the navigator has its devices running (DeviceGate.ready): while it sets one up
        # again (a handshake after a restart), it is not settled, so time cannot run between
        # one command and the next by how fast this machine answers.
        self.ready = ready
        self.timeout_s = timeout_s
        self.note = note
        self.tree: NavigatorTree | None = None
        self.off = ""  # why these holds are off ("" while they are on)
        self._last_scan: float | None = None
        self._interval = lidar_h.period_s
        self._tx = 0
        self._checked = self._noted = False
        loop.add_flush(self._after_iteration)

    def watch(self, tree: NavigatorTree | None, why_not: str = "") -> None:
        self.tree = tree
        if tree is None:
            self.off = why_not or "no navigator process to look at"

    def scan_held(self, now: float) -> None:
        """A horizontal scan was written that the navigator owes an answer to."""
        self._last_scan = now
        s = self.lidar_h.stream
        if s is not None:
            self._interval = (s.skip + 1) * self.lidar_h.period_s

    def silent(self, now: float) -> bool:
        return (self._last_scan is not None
                and now - self._last_scan > SILENT_AFTER_INTERVALS * self._interval)

    def silent_from(self) -> float:
        """A simulated time before which `silent` stays false if no scan comes (a hair early)."""
        if self._last_scan is None:
            return math.inf
        return self._last_scan + SILENT_AFTER_INTERVALS * self._interval - 1e-9

    def _after_iteration(self) -> None:
        tx = sum(p.tx_bytes for p in self.ports)
        wrote, self._tx = tx != self._tx, tx
        now = self.loop.clock.now
        if not wrote or self.loop.holding or not self.silent(now) or self.loop.mode != "lockstep":
            return
        if not self._checked and not self.off:
            self._checked = True
            try:
                assert self.tree is not None
                self.tree.check(self.ports)
            except Unobservable as e:
                self.off = str(e)
        if self.off:
            if not self._noted:
                self._noted = True
                self.note(now, f"lockstep: holds while the horizontal scanner is silent are off: "
                               f"{self.off}")
            return
        self.loop.hold(self._settled, self.timeout_s, f"navigator settling at t={now:.3f}s",
                       poll_s=SETTLE_POLL_S, on_timeout=self._never_settled)

    def _never_settled(self) -> None:
        self.off = f"it never settled within {self.timeout_s:g} s (it never blocks on its devices)"

    def _settled(self) -> bool:
        assert self.tree is not None
        if not self.ready():
            return False
        try:
            # A navigator that has exited waits for nothing: time stands still until the
            # session sees the exit and ends the run at this instant.
            return self.tree.settled(self.ports) and _alive(self.tree.pid)
        except Unobservable as e:
            self.off = str(e)
            return True


class Unplugs:
    """Lockstep: a port a fault unplugs closes only once the navigator has read every byte
    written to it before (`quiescence.NavigatorTree.delivered`), simulated time holding at the
    unplug's instant meanwhile. A pty's hang-up discards what its client has not read, so a
    close at once raced the navigator's reading of the last scan: a vertical scan written at
    the unplug's instant was taken in or lost by how busy the machine was. Where the navigator
    cannot be looked at, the port closes at once, as a real unplug would."""

    def __init__(self, loop: EventLoop, ports: list[PtyPort], timeout_s: float) -> None:
        self.loop, self.timeout_s = loop, timeout_s
        self.tree: NavigatorTree | None = None
        if loop.mode == "lockstep":
            for port in ports:
                port.defer_unplug = self._unplugged

    def watch(self, tree: NavigatorTree | None) -> None:
        self.tree = tree

    def _unplugged(self, port: PtyPort, now: float) -> None:
        if self.tree is None:
            port.finish_unplug()
            return
        tree = self.tree

        def read_all() -> bool:
            if port.unplugging:
                try:
                    done = tree.delivered(port)
                except Unobservable:
                    done = True
                if done:
                    port.finish_unplug()
            return not port.unplugging

        self.loop.hold(read_all, self.timeout_s, f"{port.path} unplugged at t={now:.3f}s",
                       poll_s=SETTLE_POLL_S, on_timeout=port.finish_unplug)


def _alive(pid: int) -> bool:
    """Whether process `pid` runs (neither ended nor a zombie waiting to be reaped)."""
    try:
        state = (PROC / str(pid) / "stat").read_text().rpartition(")")[2].split()[0]
    except (OSError, IndexError):
        return False
    return state not in DEAD


def scan_ranges(dev: ScipDevice) -> tuple[np.ndarray, np.ndarray] | None:
    """Ranges in metres (inf for error codes) and angles of the revolution just sent."""
    last = dev.sampler.last
    if last is None:
        return None
    d = last[0][dev.sampler.measurable].astype(float)
    r = np.where(d >= dev.model.dmin, d / 1000.0, np.inf)
    return r, dev.sampler.angles  # the sampler's own (steps - AFRT) * 2 pi / ARES: not to be written

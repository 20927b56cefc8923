"""The devices every bench shares: the two scanners on their ptys, and the gate that holds
lockstep time while a navigator sets them up.

The vertical scanner is added to the loop before the horizontal one: at a shared instant its
scan is written first, so when the navigator has a horizontal scan complete, everything older is
there too.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from emulators.loop import EventLoop, SimClock
from emulators.pixhawk.stub import PixhawkStub
from emulators.scip.device import Revolutions, ScanHook, ScipDevice
from emulators.scip.models import ScannerModel
from emulators.scip.room import RangeSource
from emulators.transports import attach, parse_link

# Wall seconds the lockstep start waits for a navigator to open the vertical scanner.
VERTICAL_GRACE_S = 3.0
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
    taken not to use it (only its start then depends on this machine's speed)."""

    def __init__(self, loop: EventLoop, lidar_h: ScipDevice, lidar_v: ScipDevice, stub: PixhawkStub,
                 timeout_s: float, wall: Callable[[], float] = time.monotonic) -> None:
        self.loop = loop
        self.lidar_h, self.lidar_v, self.stub = lidar_h, lidar_v, stub
        self.timeout_s = timeout_s
        self._wall = wall
        self._wall0: float | None = None

    def _scanner_ready(self, dev: ScipDevice, required: bool) -> bool:
        if dev.streaming or not dev.port.is_open:
            return True  # streaming, or unplugged by a fault (its time must run)
        if dev.error_code is not None or dev.stalled_until > dev.clock.now:
            return True  # a fault keeps it from streaming; holding time would never end it
        return not required and dev.port.connects == 0

    def ready(self) -> bool:
        if self._wall0 is None:
            self._wall0 = self._wall()
        v_required = self._wall() - self._wall0 < VERTICAL_GRACE_S
        return (self._scanner_ready(self.lidar_h, True)
                and self._scanner_ready(self.lidar_v, v_required)
                and self.stub.links[0].link.port.connected)

    def hold_until_ready(self) -> None:
        """Lockstep: while the navigator sets up (or re-opens) a device, simulated time waits for
        it, so a run does not depend on how fast the navigator starts on this machine."""
        if self.loop.mode == "lockstep" and not self.loop.holding and not self.ready():
            self.loop.hold(self.ready, self.timeout_s, "navigator setting up its devices")

    def navigator_connected(self) -> bool:
        return self.lidar_h.port.connects > 0 or self.stub.links[0].link.port.connects > 0

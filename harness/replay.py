"""Re-feeding a recording's device bytes to a navigator, in the recorded order, to check that
what the navigator sends back is byte for byte what it sent in the run.

Order is the recording's: bytes the devices sent are written to fresh ptys; before each chunk
that followed something the navigator sent, the replay waits until the navigator has sent that
much on that link (a wall-clock timeout ends it). A navigator that takes its time from the
devices' timestamps, as the contract asks, answers identically; one that reads its own clock does
not, and the first differing byte is reported.
"""

from __future__ import annotations

import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from emulators.loop import EventLoop
from emulators.pty import PtyPort
from harness.devices import LINK_FILES
from harness.fixtures import DEFAULT_NAV
from harness.record import RunRecord
from harness.session import Session

WAIT_S = 10.0


@dataclass
class ReplayOutcome:
    """Per link, the first byte where the navigator's answer differs (none: identical)."""

    expected_bytes: int
    links: int
    differences: dict[str, str] = field(default_factory=dict)

    @property
    def identical(self) -> bool:
        return not self.differences


def replay_bytes(rec: RunRecord, nav: str | None) -> ReplayOutcome:
    """Feed `rec`'s device bytes to the navigator (the recorded template by default)."""
    navmeta = rec.metadata.get("navigator", {})
    expected: dict[str, bytearray] = defaultdict(bytearray)
    for c in rec.raw:
        if c.direction == "rx":
            expected[c.link] += c.data
    got: dict[str, bytearray] = defaultdict(bytearray)
    loop = EventLoop(mode="lockstep")
    with tempfile.TemporaryDirectory(prefix="hil-replay-") as tmp:
        workdir = Path(tmp) / "nav"
        workdir.mkdir()
        session = Session(workdir, link_prefix="hil-replay-links-")
        ports: dict[str, PtyPort] = {}
        try:
            for link, fname in LINK_FILES.items():
                port = PtyPort(session.link_dir / fname, out_limit=1 << 24,
                               on_bytes=lambda b, t, link=link: got[link].extend(b))
                ports[link] = port
                loop.add(port)
            mission = Path(tmp) / "mission.toml"
            mission.write_text(navmeta.get("mission", ""))
            values = {"lidar_h": str(ports["lidar_h"].path), "lidar_v": str(ports["lidar_v"].path),
                      "mavlink": f"serial:{ports['mavlink'].path}:921600", "mission": str(mission),
                      "alpha": navmeta.get("alpha", "90"), "rate": navmeta.get("rate", "40")}
            proc = session.start(nav or navmeta.get("template") or DEFAULT_NAV, values)
            _feed(rec, loop, ports, got, proc.poll)
        finally:
            session.close()
            for p in ports.values():
                p.close()
    outcome = ReplayOutcome(sum(len(v) for v in expected.values()), len(expected))
    for link, want in expected.items():
        have = bytes(got[link])
        if have[: len(want)] != bytes(want):
            n = min(len(have), len(want))
            i = next((k for k in range(n) if have[k] != want[k]), n)
            outcome.differences[link] = f"differs at byte {i} of {len(want)} (got {len(have)} bytes)"
    return outcome


def _feed(rec: RunRecord, loop: EventLoop, ports: dict[str, PtyPort], got: dict[str, bytearray],
          exited: Callable[[], int | None]) -> None:
    need: dict[str, int] = defaultdict(int)
    expected_total: dict[str, int] = defaultdict(int)
    for c in rec.raw:
        if c.direction == "rx":
            expected_total[c.link] += len(c.data)
    for c in rec.raw:
        if c.direction == "rx":
            need[c.link] += len(c.data)
            continue
        # Before writing, the navigator must have said everything it said before this.
        deadline = time.monotonic() + WAIT_S
        while any(len(got[k]) < n for k, n in need.items()):
            if exited() is not None or time.monotonic() > deadline:
                break
            loop.run_once()
        port = ports[c.link]
        while not port.connected and time.monotonic() < deadline and exited() is None:
            loop.run_once()
        port.write(c.data, 0.0)
        while port.queued_bytes:
            loop.run_once()
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline and any(len(got[k]) < n for k, n in expected_total.items()):
        loop.run_once()


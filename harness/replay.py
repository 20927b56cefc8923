"""`hil replay RUN.mcap`: re-feed a recording's device bytes to a navigator, in the recorded order,
and check that what the navigator sends back is byte for byte what it sent in the run.

Order is the recording's: bytes the devices sent are written to fresh ptys; before each chunk
that followed something the navigator sent, the replay waits until the navigator has sent that
much on that link (a wall-clock timeout ends it). A navigator that takes its time from the
devices' timestamps, as the contract asks, answers identically; one that reads its own clock does
not, and the first differing byte is reported.
"""

from __future__ import annotations

import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from mcap.reader import make_reader

from emulators.loop import EventLoop
from emulators.pty import PtyPort
from harness.process import NavProcess, expand
from harness.run import DEFAULT_NAV

LINK_FILES = {"lidar_h": "ttyACM0", "lidar_v": "ttyACM1", "mavlink": "ttyS1"}
WAIT_S = 10.0


def read_recording(path: Path) -> tuple[dict[str, dict[str, str]], list[tuple[int, str, str, bytes]]]:
    """Metadata and the raw chunks (sequence, link, direction, bytes) in recorded order."""
    chunks = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        for _schema, channel, message in reader.iter_messages(topics=None):
            if not channel.topic.startswith("/raw/"):
                continue
            _, _, link, direction = channel.topic.split("/")
            chunks.append((message.sequence, link, direction, message.data))
    chunks.sort(key=lambda c: c[0])
    return meta, chunks


def replay(recording: Path, nav: str | None) -> int:
    meta, chunks = read_recording(recording)
    if not chunks:
        print(f"hil replay: {recording} holds no raw device bytes", file=sys.stderr)
        return 2
    navmeta = meta.get("navigator", {})
    expected: dict[str, bytearray] = defaultdict(bytearray)
    for _, link, d, data in chunks:
        if d == "rx":
            expected[link] += data
    got: dict[str, bytearray] = defaultdict(bytearray)
    loop = EventLoop(mode="lockstep")
    with tempfile.TemporaryDirectory(prefix="hil-replay-") as tmp:
        tmpd = Path(tmp)
        ports = {}
        for link, fname in LINK_FILES.items():
            port = PtyPort(tmpd / fname, out_limit=1 << 24,
                           on_bytes=lambda b, t, link=link: got[link].extend(b))
            ports[link] = port
            loop.add(port)
        mission = tmpd / "mission.toml"
        mission.write_text(navmeta.get("mission", ""))
        workdir = tmpd / "nav"
        workdir.mkdir()
        values = {"lidar_h": ports["lidar_h"].path, "lidar_v": ports["lidar_v"].path,
                  "mavlink": f"serial:{ports['mavlink'].path}:921600", "mission": str(mission),
                  "alpha": navmeta.get("alpha", "90"), "rate": navmeta.get("rate", "40"),
                  "workdir": str(workdir)}
        proc = NavProcess(expand(nav or navmeta.get("template") or DEFAULT_NAV, values), {}, workdir)
        proc.start()
        need: dict[str, int] = defaultdict(int)
        problem = ""
        try:
            for _, link, d, data in chunks:
                if d == "rx":
                    need[link] += len(data)
                    continue
                # Before writing, the navigator must have said everything it said before this.
                deadline = time.monotonic() + WAIT_S
                while any(len(got[k]) < n for k, n in need.items()):
                    if proc.poll() is not None or time.monotonic() > deadline:
                        break
                    loop.run_once()
                port = ports[link]
                while not port.connected and time.monotonic() < deadline and proc.poll() is None:
                    loop.run_once()
                port.write(data, 0.0)
                while port.queued_bytes:
                    loop.run_once()
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline and any(len(got[k]) < len(v) for k, v in expected.items()):
                loop.run_once()
        finally:
            proc.stop()
            for p in ports.values():
                p.close()
    for link, want in expected.items():
        have = bytes(got[link])
        if have[: len(want)] != bytes(want):
            i = next((k for k in range(min(len(have), len(want))) if have[k] != want[k]), min(len(have), len(want)))
            problem += f"\n  {link}: differs at byte {i} of {len(want)} (got {len(have)} bytes)"
    if problem:
        print(f"replay of {recording}: NOT identical{problem}")
        return 1
    total = sum(len(v) for v in expected.values())
    print(f"replay of {recording}: identical ({total} navigator bytes on {len(expected)} links)")
    return 0

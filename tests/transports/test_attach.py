"""`hil run --attach` (harness/run.py's attach option): the harness serves the devices on real
transports and waits; orthonav is started by the test itself, outside the harness, on TCP
scanners and a UDP or TCP autopilot link, and flies the short hop scenario in realtime. The
scan-to-setpoint latency (wall time from a horizontal scan written to the next setpoint taken
in) is printed next to the same flight over ptys with the navigator started by the harness."""

from __future__ import annotations

import dataclasses
import json
import os
import select
import subprocess
import sys
import threading
import time
import tty
from pathlib import Path

import numpy as np
import pytest

from harness.fixtures import ORTHONAV, find_scenario
from harness.run import RunOptions, run_scenario

ROOT = Path(__file__).resolve().parents[2]
HOP = ROOT / "tests" / "e2e" / "data" / "hop.toml"

pytestmark = [pytest.mark.e2e, pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built")]


class Latency:
    """Wall times of horizontal scans written and setpoints taken in (as tools/bench.py)."""

    def __init__(self) -> None:
        self.scans: list[float] = []
        self.setpoints: list[float] = []

    def attach(self, rig) -> None:
        on_scan, on_msg = rig.lidar_h.on_scan_written, rig.stub.on_companion_message

        def scan(dev, now):
            self.scans.append(time.monotonic())
            on_scan(dev, now)

        def msg(m, now):
            if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
                self.setpoints.append(time.monotonic())
            on_msg(m, now)

        rig.lidar_h.on_scan_written = scan
        rig.stub.on_companion_message = msg

    def ms(self) -> tuple[float, float, int]:
        sp = np.asarray(self.setpoints)
        lat = []
        for t in self.scans:
            i = np.searchsorted(sp, t)
            if i < len(sp) and sp[i] - t < 0.1:  # answers to scans, not gaps before takeoff
                lat.append((sp[i] - t) * 1000)
        return float(np.median(lat)), float(np.percentile(lat, 99)), len(lat)


def _orthonav(sc, out: Path, where: dict) -> subprocess.Popen:
    argv = [str(ORTHONAV), "--lidar-h", where["lidar_h"]["navigator"],
            "--lidar-v", where["lidar_v"]["navigator"], "--mavlink", where["mavlink"]["navigator"],
            "--mission", str(out / "nav" / "mission.toml"), "--alpha", f"{sc.navigator.alpha_deg:g}",
            "--rate", f"{sc.devices.lidar_h.rate_hz:g}",
            "--trajectory-out", str(out / "attached.tum")]
    log = open(out / "attached.stderr", "wb")  # noqa: SIM115 (closed with the process)
    p = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log)
    log.close()
    return p


def _stop(p: subprocess.Popen | None) -> None:
    if p is None:
        return
    if p.poll() is None:
        p.terminate()
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


LINKS = {
    "tcp+udp": {"lidar_h": "tcp:127.0.0.1:0", "lidar_v": "tcp:127.0.0.1:0",
                "mavlink": "udpin:127.0.0.1:0"},
    "tcp+tcp": {"lidar_h": "tcp:127.0.0.1:0", "lidar_v": "tcp:127.0.0.1:0",
                "mavlink": "tcp:127.0.0.1:0"},
}


@pytest.mark.parametrize("kind", sorted(LINKS))
def test_attached_orthonav_flies_hop(tmp_path, kind):
    sc = find_scenario(HOP)
    probe = Latency()
    nav: list[subprocess.Popen] = []
    seen: list[dict] = []

    def on_attach(where: dict) -> None:
        seen.append(json.loads(json.dumps(where)))  # what `hil run --attach` prints
        nav.append(_orthonav(sc, tmp_path, where))

    opts = RunOptions(mode="realtime", out=tmp_path, quiet=True, golden=False, attach=True,
                      links=LINKS[kind], attach_timeout_s=20.0, on_attach=on_attach,
                      probe=probe.attach)
    try:
        result = run_scenario(sc, opts)
    finally:
        _stop(nav[0] if nav else None)
    assert seen and seen[0]["lidar_h"]["url"].startswith("tcp:127.0.0.1:")
    p50, p99, n = probe.ms()
    print(f"\n{kind}: scan-to-setpoint p50 {p50:.2f} ms, p99 {p99:.2f} ms over {n} scans; "
          f"{result.end_reason}")
    assert result.passed, result.summary() + (tmp_path / "attached.stderr").read_text()[-2000:]
    assert n > 100


class SerialPair:
    """Two serial devices joined like two USB-serial adapters wired TX to RX: two pty pairs whose
    masters a thread relays to each other; the slaves are the devices, opened by path."""

    def __init__(self) -> None:
        self.fds = [os.openpty() for _ in range(2)]
        self.paths = [os.ttyname(s) for _, s in self.fds]
        for m, s in self.fds:
            tty.setraw(m)
            tty.setraw(s)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._relay, daemon=True)
        self._thread.start()

    def _relay(self) -> None:
        a, b = self.fds[0][0], self.fds[1][0]
        other = {a: b, b: a}
        while not self._stop.is_set():
            r, _, _ = select.select([a, b], [], [], 0.05)
            for fd in r:
                try:
                    os.write(other[fd], os.read(fd, 65536))
                except OSError:
                    pass  # one side not open yet, or gone

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        for m, s in self.fds:
            os.close(m)
            os.close(s)


def test_attached_orthonav_on_a_serial_autopilot_link(tmp_path):
    # The stub on an existing serial device (pyserial, paced at 921600 bit/s), orthonav on the
    # other end of the "cable", the scanners on TCP.
    sc = find_scenario(HOP)
    pair = SerialPair()
    probe = Latency()
    nav: list[subprocess.Popen] = []

    def on_attach(where: dict) -> None:
        where["mavlink"]["navigator"] = f"serial:{pair.paths[1]}:921600"
        nav.append(_orthonav(sc, tmp_path, where))

    links = {**LINKS["tcp+udp"], "mavlink": f"serial:{pair.paths[0]}:921600"}
    opts = RunOptions(mode="realtime", out=tmp_path, quiet=True, golden=False, attach=True,
                      links=links, on_attach=on_attach, probe=probe.attach)
    try:
        result = run_scenario(sc, opts)
    finally:
        _stop(nav[0] if nav else None)
        pair.close()
    p50, p99, n = probe.ms()
    print(f"\ntcp+serial(921600): scan-to-setpoint p50 {p50:.2f} ms, p99 {p99:.2f} ms over {n} scans")
    assert result.passed, result.summary() + (tmp_path / "attached.stderr").read_text()[-2000:]


def test_pty_baseline_latency(tmp_path):
    # The same flight with the harness starting orthonav on ptys: the figure to compare with.
    sc = find_scenario(HOP)
    probe = Latency()
    result = run_scenario(sc, RunOptions(mode="realtime", out=tmp_path, quiet=True, golden=False,
                                         probe=probe.attach))
    p50, p99, n = probe.ms()
    print(f"\npty: scan-to-setpoint p50 {p50:.2f} ms, p99 {p99:.2f} ms over {n} scans")
    assert result.passed, result.summary()


def test_attach_refuses_lockstep_and_accelerated(tmp_path):
    for mode in ("lockstep", "accelerated"):
        r = subprocess.run([sys.executable, "-m", "harness.cli", "run", str(HOP), "--attach",
                            "--mode", mode, "--out", str(tmp_path / mode)],
                           cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert r.returncode == 2, r.stderr
        assert "realtime only" in r.stderr and "lockstep holds simulated time" in r.stderr


def test_attach_without_a_navigator_ends_never_opened(tmp_path):
    sc = dataclasses.replace(find_scenario(HOP))
    lines: list[dict] = []
    result = run_scenario(sc, RunOptions(out=tmp_path, quiet=True, golden=False, attach=True,
                                         links={"lidar_h": "tcp:127.0.0.1:0"},
                                         attach_timeout_s=1.0, on_attach=lines.append))
    assert lines[0]["lidar_h"]["url"].startswith("tcp:")
    assert lines[0]["lidar_v"]["url"].startswith("/")  # the scenario's default: a pty
    assert not result.passed and "never opened" in result.end_reason


def test_scenario_names_transports(tmp_path):
    from harness.scenario import ScenarioError, load_scenario

    (tmp_path / "room.toml").write_text((HOP.parent / "room.toml").read_text())
    base = HOP.read_text()
    good = tmp_path / "good.toml"
    good.write_text(base + '\n[devices.lidar_h]\nlink = "tcp:127.0.0.1:10940"\n'
                    '[devices.mavlink]\nlink = "udpin:127.0.0.1:14540"\n')
    d = load_scenario(good).devices
    assert (d.lidar_h.link, d.lidar_v.link, d.mavlink) == ("tcp:127.0.0.1:10940", None,
                                                           "udpin:127.0.0.1:14540")
    bad = tmp_path / "bad.toml"
    bad.write_text(base + '\n[devices.lidar_v]\nlink = "tcp:host:port"\n')
    with pytest.raises(ScenarioError, match="link"):
        load_scenario(bad)


def test_cli_prints_where_and_gives_up_without_a_navigator(tmp_path):
    r = subprocess.run([sys.executable, "-m", "harness.cli", "run", str(HOP), "--attach",
                        "--link-h", "tcp:127.0.0.1:0", "--mavlink", "udpin:127.0.0.1:0",
                        "--attach-timeout", "1", "--quiet", "--out", str(tmp_path / "out")],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    first = json.loads(r.stdout.splitlines()[0])
    assert first["attach"]["lidar_h"]["url"].startswith("tcp:127.0.0.1:")
    assert first["attach"]["mavlink"]["navigator"].startswith("udpout:127.0.0.1:")
    assert r.returncode == 1 and "never opened" in r.stdout
    r = subprocess.run([sys.executable, "-m", "harness.cli", "run", str(HOP), "--link-h", "tcp:x"],
                       cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--attach" in r.stderr

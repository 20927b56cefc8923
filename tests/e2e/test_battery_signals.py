"""A signal to a battery (`hil preflight -j 2`, `hil sweep`, `hil fuzz`) ends every worker, every
navigator and every device, removes every temporary directory and pty link, keeps what was
recorded, and exits with 128 plus the signal's number; SIGKILL to the battery's process (no
clean-up of its own possible) still leaves no process behind.

Every process of the battery's tree carries a marker in its environment (the navigators inherit
the harness's), so one that outlived its parent and was handed to init is still found; the
battery's temporary directory is its own, so nothing another test leaves counts.
"""

import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest
from mcap.reader import make_reader

from harness.fixtures import ORTHONAV

pytestmark = [pytest.mark.e2e, pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built")]

MARK = "HIL_TEST_BATTERY_MARK"
BATTERY = "".join(f'[[run]]\nscenario = "office_loop"\nseed = {s}\n\n' for s in (1, 2, 3, 4))
# Wall seconds for a hang to show; nothing waits this long when all is well.
HANG_S = 120.0


def _marked(mark: str) -> dict[int, str]:
    """Live processes whose environment carries `mark`: pid -> command line."""
    want = f"{MARK}={mark}".encode()
    out = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            if want not in (d / "environ").read_bytes().split(b"\0"):
                continue
            if (d / "stat").read_text().rpartition(")")[2].split()[0] == "Z":
                continue
            out[int(d.name)] = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:  # ended meanwhile, or not ours to read
            continue
    return out


def _await(what: str, cond, p: subprocess.Popen | None = None) -> None:
    deadline = time.monotonic() + HANG_S
    while not cond():
        assert p is None or p.poll() is None, f"the battery ended before {what}"
        assert time.monotonic() < deadline, f"no {what} within {HANG_S:g} s"
        time.sleep(0.05)


def _battery(tmp_path: Path, argv: list[str], sig: int, group: bool) -> tuple[subprocess.Popen, str, Path]:
    """Start `hil ARGV` with a marked environment and a temporary directory of its own, wait
    until two navigators fly, send `sig` (to its process group, as a terminal's Ctrl-C does, or
    to its process alone, as `kill` does), and wait for the battery and its tree to end."""
    mark = uuid.uuid4().hex
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, MARK: mark, "TMPDIR": str(tmp)}
    err = tmp_path / "stderr"
    with open(err, "wb") as e:
        p = subprocess.Popen([sys.executable, "-m", "harness.cli", *argv], stdout=subprocess.DEVNULL,
                             stderr=e, env=env, start_new_session=True)
    try:
        def flying() -> bool:
            navs = [c for c in _marked(mark).values() if c.startswith(str(ORTHONAV))]
            return len(navs) >= 2 and len(list(tmp.glob("hil-*"))) >= 2

        _await("two navigators in flight", flying, p)
        (os.killpg if group else os.kill)(p.pid, sig)
        p.wait(timeout=HANG_S)  # only a hang reaches the timeout
        _await("end of every process of the battery's tree", lambda: not _marked(mark))
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        for pid in _marked(mark):  # what the test found left, ended so the next tests run clean
            os.kill(pid, signal.SIGKILL)
    return p, err.read_text(), tmp


def _finalized(mcap: Path) -> bool:
    with open(mcap, "rb") as f:
        summary = make_reader(f).get_summary()
    return summary is not None and any(c.topic == "/verdict" for c in summary.channels.values())


def _check_recordings(runs: list[Path]) -> None:
    """The two flights in the air when the signal came were recorded whole; the battery's other
    flights were never started (none began after the signal)."""
    assert len(runs) == 2, f"flights started: {[d.name for d in runs]}"
    for d in runs:
        assert _finalized(d / "run.mcap"), f"{d.name}: recording not finalized"
        assert (d / "metrics.json").exists(), f"{d.name}: no metrics.json"


@pytest.mark.parametrize(("sig", "group", "status"), [
    (signal.SIGINT, True, 130),  # Ctrl-C at a terminal: the whole foreground group
    (signal.SIGTERM, False, 143),  # `kill PID`: the battery's process alone
], ids=["ctrl-c", "sigterm"])
def test_a_signal_to_preflight_leaves_nothing_behind(tmp_path, sig, group, status):
    battery = tmp_path / "battery.toml"
    battery.write_text(BATTERY)
    out = tmp_path / "out"
    p, err, tmp = _battery(tmp_path, ["preflight", "--battery", str(battery), "--out", str(out),
                                      "-j", "2"], sig, group)
    assert not list(tmp.iterdir()), f"left in the temporary directory: {list(tmp.iterdir())}"
    _check_recordings(sorted(out.iterdir()))
    assert p.returncode == status, err
    assert f"interrupted by {signal.Signals(sig).name}" in err, err


def test_sigterm_to_a_sweep_leaves_nothing_behind(tmp_path):
    out = tmp_path / "out"
    p, err, tmp = _battery(tmp_path, ["sweep", "drop_frames", "--out", str(out), "-j", "2"],
                           signal.SIGTERM, False)
    assert not list(tmp.iterdir())
    _check_recordings(sorted(out.iterdir()))
    assert p.returncode == 143, err


def test_sigterm_to_a_fuzz_run_leaves_nothing_behind(tmp_path):
    out = tmp_path / "out"
    p, err, tmp = _battery(tmp_path, ["fuzz", "--budget", "6", "--seed", "3", "--out", str(out),
                                      "-j", "2", "--keep-runs"], signal.SIGTERM, False)
    assert not list(tmp.iterdir())
    _check_recordings(sorted((out / "runs").iterdir()))
    assert p.returncode == 143, err


def test_sigkill_to_the_battery_still_ends_its_workers_and_navigators(tmp_path):
    """No handler runs in the killed process: the kernel tells each worker (parent-death
    signal), and each ends its flight and its navigator itself."""
    battery = tmp_path / "battery.toml"
    battery.write_text(BATTERY)
    p, err, tmp = _battery(tmp_path, ["preflight", "--battery", str(battery), "--out",
                                      str(tmp_path / "out"), "-j", "2"], signal.SIGKILL, False)
    assert p.returncode == -signal.SIGKILL
    assert not list(tmp.glob("hil-*")), f"links left: {list(tmp.glob('hil-*'))}"

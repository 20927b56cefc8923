"""The pty layer: raw slave, stable link, hang-up detection, bounded queue, pacing."""

import os
import time

import serial

from emulators.loop import EventLoop
from emulators.pty import PtyPort


def _wait(loop: EventLoop, cond, wall_s: float = 2.0) -> None:
    # Condition waits run the loop; the wall bound only guards against a hang.
    deadline = time.monotonic() + wall_s
    while not cond():
        assert time.monotonic() < deadline, "condition not reached"
        loop.run_once()


def test_link_points_at_slave_and_is_removed_on_close(tmp_path):
    link = tmp_path / "hil" / "ttyACM0"
    port = PtyPort(link)
    assert os.path.islink(link)
    assert os.readlink(link) == port.slave_path
    port.close()
    assert not os.path.lexists(link)


def test_connect_disconnect_and_raw_bytes(tmp_path):
    got: list[bytes] = []
    events: list[str] = []
    port = PtyPort(
        tmp_path / "tty0",
        on_bytes=lambda b, t: got.append(b),
        on_connect=lambda t: events.append("connect"),
        on_disconnect=lambda t: events.append("disconnect"),
    )
    loop = EventLoop(mode="lockstep")
    loop.add(port)
    loop.run_once()
    assert not port.connected
    # Written while no client is there: dropped and counted, never delivered later.
    assert not port.write(b"stale", 0.0)
    assert port.dropped_bytes == 5
    with serial.Serial(port.path, 115200, timeout=1) as s:
        _wait(loop, lambda: port.connected)
        s.write(b"QT\n")
        _wait(loop, lambda: b"".join(got) == b"QT\n")  # raw: no CRLF translation, no echo
        port.write(b"QT\n00P\n\n", loop.clock.now)
        loop.run_once()
        assert s.read(8) == b"QT\n00P\n\n"
    _wait(loop, lambda: not port.connected)
    assert events == ["connect", "disconnect"]
    port.close()


def test_bounded_queue_drops_whole_writes(tmp_path):
    port = PtyPort(tmp_path / "tty1", out_limit=100, baud=9600)
    loop = EventLoop(mode="lockstep")
    loop.add(port)
    with serial.Serial(port.path, 9600, timeout=1):
        _wait(loop, lambda: port.connected)
        assert port.write(b"x" * 64, 0.0)  # one burst goes out, the line is then busy
        assert port.write(b"y" * 90, 0.0)  # waits in the device's buffer
        assert not port.write(b"z" * 20, 0.0)  # would exceed the 100-byte buffer
        assert port.dropped_bytes == 20 and port.queued_bytes == 90
    port.close()


def test_pacing_takes_ten_bits_per_byte(tmp_path):
    port = PtyPort(tmp_path / "tty2", baud=9600)
    loop = EventLoop(mode="lockstep")
    loop.add(port)
    with serial.Serial(port.path, 9600, timeout=1) as s:
        _wait(loop, lambda: port.connected)
        port.write(b"z" * 960, loop.clock.now)
        t0 = loop.clock.now
        _wait(loop, lambda: port.queued_bytes == 0)
        # 960 bytes at 960 bytes/s: the last burst leaves about one second after the first.
        assert 0.9 < loop.clock.now - t0 < 1.0
        assert s.read(960) == b"z" * 960
    port.close()


def test_unplug_and_replug_at_the_same_link(tmp_path):
    link = tmp_path / "ttyACM0"
    port = PtyPort(link)
    first = port.slave_path
    port.unplug(0.0)
    assert not os.path.lexists(link)
    port.replug()
    assert os.readlink(link) == port.slave_path
    assert port.is_open and first  # a fresh pty (the kernel may reuse the number)
    port.close()

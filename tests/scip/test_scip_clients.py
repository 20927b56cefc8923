"""Real clients' startup sequences through a real pty, as docs/SCIP.md section 6 describes them.

The device runs in its faithful mode (replies on scan boundaries) with its loop in real time in
a background thread; the client side is pyserial with each client's own timeouts.
"""

import re
import time

import pytest

from emulators.scip.codec import checksum, decode, parse_reply

URG_CONNECT_TIMEOUT = 0.14  # urg_library: 140 ms per character while connecting (6.1)


class UrgLibrary:
    """What urg_library 1.2.7 sends and checks (docs/SCIP.md 6.1), with data sums enforced as
    urg_node2 does."""

    def __init__(self, c) -> None:
        self.c = c
        self.sent: list[bytes] = []

    def send(self, cmd: bytes) -> None:
        self.sent.append(cmd)
        self.c.send(cmd + b"\n")

    def drain(self) -> None:
        # Read until a 140 ms silence.
        while not self.c.silent_for(URG_CONNECT_TIMEOUT):
            pass

    def response(self, cmd: bytes, timeout: float) -> list[bytes]:
        """scip_response: echo, 3-char (or 1-char SCIP 1.1) status, summed lines, empty line."""
        echo = self.c.read_line(timeout)
        assert echo.startswith(cmd), (echo, cmd)
        status = self.c.read_line(timeout)
        assert len(status) in (1, 3)
        if len(status) == 3:
            assert checksum(status[:2]) == status[2:]
        lines = [status]
        while line := self.c.read_line(timeout):
            assert line[-1:] in (checksum(line[:-1]), checksum(line[:-2])), line
            lines.append(line)
        return lines

    def open(self) -> dict[str, int]:
        self.c.flush_input()  # tcflush
        self.send(b"")
        self.drain()
        self.send(b"QT")
        status = self.response(b"QT", URG_CONNECT_TIMEOUT * 10)[0]
        if status == b"E":  # SCIP 1.1: switch
            self.drain()
            self.send(b"SCIP2.0")
            assert self.response(b"SCIP2.0", URG_CONNECT_TIMEOUT * 10)[0] == b"0"
            self.drain()
        elif status == b"0Ee":  # time-adjust mode
            self.send(b"TM2")
            assert self.response(b"TM2", 1.0)[0] == b"00P"
        else:
            assert status == b"00P"
        self.send(b"PP")
        lines = self.response(b"PP", URG_CONNECT_TIMEOUT * 10)
        assert len(lines) - 1 >= 8
        pp = {k.decode(): v for k, _, v in (x[:-2].partition(b":") for x in lines[1:])}
        params = {k: int(pp[k]) for k in ("DMIN", "DMAX", "ARES", "AMIN", "AMAX", "AFRT", "SCAN")}
        assert params["SCAN"] > 0
        return params

    def get_distance(self, cmd: bytes, timeout: float) -> tuple[int, list[int]]:
        """receive_data: the echo must be 15 characters; start, end, cluster come from it."""
        echo = self.c.read_line(timeout)
        assert len(echo) == 15 and echo[:2] == cmd[:2], echo
        status = self.c.read_line(timeout)
        assert len(status) == 3 and checksum(status[:2]) == status[2:]
        if status == b"00P":  # the ack: empty line, then the first scan
            assert self.c.read_line(timeout) == b""
            return self.get_distance(cmd, timeout)
        assert status == b"99b"
        start, end, cl = int(echo[2:6]), int(echo[6:10]), max(1, int(echo[10:12]))
        stamp = decode(self.c.read_line(timeout)[:4])  # its sum is not checked
        data = b""
        while line := self.c.read_line(timeout):
            assert checksum(line[:-1]) == line[-1:], "data checksum"
            data += line[:-1]
        values = [decode(data[i : i + 3]) for i in range(0, len(data), 3)]
        assert len(values) <= end - start + 1 and len(values) >= (end - start + 1) // cl
        return stamp, values

    def stop_measurement(self) -> None:
        self.send(b"QT")
        for _ in range(3):
            raw = self.c.read_message(1.0)
            if raw.startswith(b"QT\n"):
                assert parse_reply(raw).status == b"00"
                return
        raise AssertionError("no QT reply")


@pytest.mark.parametrize(("model", "first"), [("UTM-30LX", 0), ("URG-04LX", 44)])
def test_urg_library_startup_and_counted_stream(scip, client, model, first):
    dev, runner = scip(model, instant=False)
    urg = UrgLibrary(client(dev.port.path))
    p = urg.open()
    assert p["AMIN"] == first
    timeout_s = (int(60e6 / p["SCAN"]) >> 6) / 1000  # scan_usec >> 6 ms: 390 / 1562 ms
    cmd = b"MD%04d%04d01%d%02d" % (p["AMIN"], p["AMAX"], 0, 3)
    urg.send(cmd)
    stamps = []
    for _ in range(3):
        stamp, values = urg.get_distance(cmd, timeout_s)
        assert len(values) == p["AMAX"] - p["AMIN"] + 1
        stamps.append(stamp)
    assert stamps == sorted(stamps) and len(set(stamps)) == 3
    urg.stop_measurement()  # the extra QT urg_library sends after a counted stream
    expected = [b"", b"QT", b"PP", cmd, b"QT"]
    if model == "URG-04LX":
        expected.insert(2, b"SCIP2.0")
    assert urg.sent == expected  # the traffic docs/SCIP.md 6.1 observed
    runner.wait_for(lambda: not dev.streaming and not dev.laser_on)


def test_urg_library_recovers_from_time_adjust_mode(scip, client):
    dev, runner = scip("UTM-30LX", instant=False)
    c = client(dev.port.path)
    assert c.reply(b"TM0").status == b"00"
    urg = UrgLibrary(c)
    urg.open()
    assert b"TM2" in urg.sent and not dev.time_adjust


@pytest.mark.parametrize("model", ["UTM-30LX", "URG-04LX"])
def test_urg_node_switch_with_trailing_nul(scip, client, model):
    dev, runner = scip(model, instant=False)
    c = client(dev.port.path)
    c.send(b"SCIP2.0\n\0")  # urg_node's setToSCIP2 writes these 9 bytes (docs/SCIP.md 6.2)
    assert c.read_line() == b"SCIP2.0"
    c.read_message()  # the rest: "0" (switched) or "0Ee" (already SCIP 2.0)
    assert dev.scip_version == "2.0"
    c.send(b"QT\n")
    assert c.read_message() == b"QT\n00P\n\n"  # the NUL did not end up in the next command


class HokuyoNode:
    """ROS1 hokuyo_node's sendCmd (docs/SCIP.md 6.3): skip to the echo, check the status sum,
    leave the trailing empty line for the next read to skip."""

    def __init__(self, c) -> None:
        self.c = c

    def send_cmd(self, cmd: bytes) -> int:
        self.c.send(cmd + b"\n")
        while not self.c.read_line(1.0).startswith(cmd):
            pass
        status = self.c.read_line(1.0)
        if len(status) != 3 or checksum(status[:2]) != status[2:] or not status[:2].isdigit():
            raise OSError(f"bad status {status!r}")
        return int(status[:2])

    def lines_until_empty(self) -> list[bytes]:
        out = []
        while line := self.c.read_line(1.0):
            out.append(line)
        return out

    def reset(self) -> None:
        self.send_cmd(b"TM2")  # its error is ignored
        assert self.send_cmd(b"RS") == 0
        self.c.flush_input()
        assert self.send_cmd(b"RS") == 0


@pytest.mark.parametrize("model", ["UTM-30LX", "URG-04LX"])
def test_hokuyo_node_open_sequence(scip, client, model):
    dev, runner = scip(model, instant=False)
    hn = HokuyoNode(client(dev.port.path))
    try:
        hn.reset()
    except OSError:  # SCIP 1.1: TM2 answered E
        hn.c.send(b"SCIP2.0\n")
        hn.c.read_line(1.0)
        hn.reset()
    assert hn.send_cmd(b"PP") == 0
    pp = hn.lines_until_empty()
    assert any(x.startswith(b"SCAN:") for x in pp) and len(pp) == 8
    assert hn.send_cmd(b"VV") == 0
    vv = hn.lines_until_empty()
    seri = [x[5:-2] for x in vv if x.startswith(b"SERI:")][0]
    assert seri in (b"00903971", b"H0706400")
    # requestScans / serviceScan: 99, a summed timestamp line of exactly t4 + s, summed data.
    assert hn.send_cmd(b"MD%04d%04d%02d%01d%02d" % (dev.model.afrt, dev.model.afrt + 9, 1, 0, 2)) == 0
    hn.c.read_line(1.0)  # the ack's empty line
    last = -1
    for _ in range(2):
        hn.c.read_line(1.0)
        assert hn.c.read_line(1.0) == b"99b"
        ts = hn.c.read_line(1.0)
        assert len(ts) == 5 and checksum(ts[:4]) == ts[4:]
        assert decode(ts[:4]) > last
        last = decode(ts[:4])
        for line in hn.lines_until_empty():
            assert checksum(line[:-1]) == line[-1:]


def test_client_closing_mid_stream_leaves_device_ready(scip, client):
    dev, runner = scip("UTM-30LX", instant=False)
    c1 = client(dev.port.path)
    c1.reply(b"MD0000108001000")
    for _ in range(3):
        assert parse_reply(c1.read_message()).status == b"99"
    c1.close()
    runner.wait_for(lambda: not dev.port.connected)
    assert not dev.streaming and not dev.laser_on
    c2 = client(dev.port.path)
    t = time.monotonic()
    c2.send(b"QT\n")
    assert c2.read_message() == b"QT\n00P\n\n"  # clean: no stale scan before it
    assert time.monotonic() - t < 0.2  # one scan period, plus scheduling slack
    assert c2.silent_for(0.1)


AIST_KEYS = {
    "VV": {"VEND", "PROD", "FIRM", "PROT", "SERI"},
    "PP": {"MODL", "DMIN", "DMAX", "ARES", "AMIN", "AMAX", "AFRT", "SCAN"},
    "II": {"MODL", "LASR", "SCSP", "MESM", "SBPS", "TIME", "STAT"},
}


def test_hokuyoaist_startup_from_scip11(scip, client):
    # hokuyoaist (docs/SCIP.md 6.4): VV; on failure V, FIRM major >= 3, SCIP2.0, skip a line;
    # then VV, PP, II parsed strictly (unknown keys throw), SCSP/SBPS/TIME in its formats.
    dev, _ = scip("URG-04LX", instant=False)
    c = client(dev.port.path)
    c.send(b"VV\n")
    assert c.read_message() == b"VV\nE\n\n"
    c.send(b"V\n")
    v = c.read_message().decode()
    firm = [x for x in v.split("\n") if x.startswith("FIRM:")][0]
    assert int(firm[5:].split(".")[0]) >= 3
    c.send(b"SCIP2.0\n")
    c.read_line()
    c.read_message()  # the rest of the switch reply
    for cmd, keys in AIST_KEYS.items():
        info = c.reply(cmd.encode()).info()
        assert set(info) == keys
    ii = c.reply(b"II").info()
    assert re.fullmatch(r"Initial\(\d+\[rpm\]\).*", ii["SCSP"])
    assert re.match(r"\d+\[bps\]", ii["SBPS"]) or ii["SBPS"] in ("USB only", "USB Full Speed")
    int(ii["TIME"], 16)

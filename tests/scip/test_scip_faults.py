"""Each fault hook, scheduled on simulated time (docs/METHOD.md section 6)."""

import os

import pytest

from emulators.scip.codec import ReplyError, checksum, parse_reply


def stream(o, until, count=b"000"):
    o.ask(b"MD05400550" + b"01" + count)
    return o.run(until=until)


def test_drop_scans(offline):
    o = offline("UTM-30LX")
    o.dev.faults.drop_scans(2, at=0.03)
    got = [parse_reply(d) for _, d in stream(o, 0.16, b"006")]
    # Scans 2 and 3 are lost; the remaining count still runs down past them.
    assert [r.echo[-2:] for r in got] == [b"05", b"02", b"01", b"00"]
    assert o.dev.scans_dropped == 2 and o.dev.scans_sent == 4
    assert o.dev.faults.log[0].name == "drop_scans" and o.dev.faults.log[0].t == 0.03


def test_corrupt_next(offline):
    o = offline("UTM-30LX")
    o.dev.faults.corrupt_next(1, at=0.03)
    out = [d for _, d in stream(o, 0.1)]
    parse_reply(out[0])
    with pytest.raises(ReplyError, match="bad sum"):
        parse_reply(out[1])
    good_lines, bad_lines = out[0].split(b"\n"), out[1].split(b"\n")
    changed = [k for k in range(3, len(bad_lines)) if bad_lines[k] != good_lines[k]]
    assert changed  # a data character changed and the line's sum no longer matches it
    k = changed[0]
    assert bad_lines[k][-1:] != checksum(bad_lines[k][:-1])
    parse_reply(out[2])


def test_corrupt_many_lines(offline):
    o = offline("UTM-30LX")
    o.dev.faults.corrupt_next(1, at=0.03, lines=5)
    o.ask(b"MD0000108000000")  # a full scan: 51 data lines
    out = [d for _, d in o.run(until=0.1)]
    lines = out[1].split(b"\n")[3:-2]
    assert len(lines) == 51
    assert sum(line[-1:] != checksum(line[:-1]) for line in lines) == 5


def test_tear_next(offline):
    o = offline("UTM-30LX")
    o.dev.faults.tear_next(1, at=0.03)
    out = [d for _, d in stream(o, 0.1)]
    assert not out[1].endswith(b"\n")  # stops mid-line
    assert out[1].count(b"\n") == 3
    parse_reply(out[2])


def test_insert_garbage(offline):
    o = offline("UTM-30LX", seed=3)
    o.dev.faults.insert_garbage(b"\xff\x00junk", at=0.01)
    o.dev.faults.insert_garbage(8, at=0.02)
    out = o.run(until=0.021)
    assert out[0] == (0.01, b"\xff\x00junk") and len(out[1][1]) == 8


def test_stall(offline):
    o = offline("UTM-30LX")
    o.dev.faults.stall(0.06, at=0.03)
    got = stream(o, 0.2)
    times = [t for t, _ in got]
    assert times == pytest.approx([0.025, 0.1, 0.125, 0.15, 0.175, 0.2])
    assert o.dev.scans_dropped == 2
    # A command during the stall is answered when it ends.
    o.dev.faults.stall(0.05, at=0.21)
    o.run(until=0.211)
    n = len(o.out)
    o.dev.feed(b"VV\n")
    assert len(o.out) == n
    after = o.run(until=0.3)
    assert any(d.startswith(b"VV\n00P") and t == pytest.approx(0.26) for t, d in after)


def test_jump_time(offline):
    o = offline("UTM-30LX")
    o.dev.faults.jump_time(10_000, at=0.04)
    stamps = [parse_reply(d).timestamp for _, d in stream(o, 0.1)]
    # The stamp is read when a scan message is built (at sweep end), so the sweep that ends
    # after the jump already shows it.
    assert stamps == [0, 10_025, 10_050, 10_075]


def test_enter_error_mid_stream_and_clear(offline):
    o = offline("UTM-30LX")
    o.dev.faults.enter_error(60, at=0.06, duration=0.1)
    got = [parse_reply(d) for _, d in stream(o, 0.1)]
    assert [r.status for r in got] == [b"99", b"99", b"60"]
    assert not o.dev.streaming and o.dev.error_code == 60
    o.run(until=0.2)
    assert o.dev.error_code is None
    assert o.ask(b"BM") == b"BM\n00P\n\n"


def test_enter_error_rejects_a_non_error_code(offline):
    o = offline("UTM-30LX")
    with pytest.raises(ValueError):
        o.dev.faults.enter_error(99)


def test_disconnect_and_replug_at_the_same_link(scip, client):
    dev, runner = scip("URG-04LX")
    link = dev.port.path
    c = client(link)
    c.send(b"SCIP2.0\n")
    assert c.read_message() == b"SCIP2.0\n0\n\n"
    c.reply(b"MD0044072501000")
    runner.call(lambda: dev.faults.disconnect(0.3))
    runner.wait_for(lambda: not dev.port.is_open)
    assert not os.path.lexists(link) and not dev.streaming
    runner.wait_for(lambda: dev.port.is_open, wall_s=3.0)
    assert os.path.islink(link)
    c.close()
    c2 = client(link)
    # Re-enumeration power-cycles it: the URG-04LX is back in SCIP 1.1.
    c2.send(b"QT\n")
    assert c2.read_message() == b"QT\nE\n\n"
    assert dev.faults.log[-1].name == "replug"


def test_scans_with_no_client_are_counted_as_dropped(scip):
    dev, runner = scip("UTM-30LX")
    runner.call(lambda: dev.feed(b"MD0000108001003\n"))
    runner.wait_for(lambda: not dev.streaming)
    assert runner.call(lambda: (dev.scans_sent, dev.scans_dropped)) == (0, 3)
    assert dev.port.dropped_bytes > 3 * 3243



def test_malformed_shapes_break_the_structure_but_no_line():
    from emulators.scip import codec
    from emulators.scip.faults import MALFORMED_SHAPES, malformed

    # A real scan message: echo, status, timestamp, three data lines, the empty line.
    lines = [b"0C3" * 21, b"0C3" * 21, b"0C3" * 5]
    echo, status, stamp = b"MD0000108001000", b"99b", b"1a2Bx"
    body = [ln + codec.checksum(ln) for ln in lines]
    msg = b"\n".join([echo, status, stamp, *body]) + b"\n\n"
    got = {shape: malformed(msg, shape) for shape in MALFORMED_SHAPES}
    assert got["status_only"] == b"MD0000108001000\n99b\n\n"
    assert got["missing_data_line"] == b"\n".join([echo, status, stamp, body[0], body[2]]) + b"\n\n"
    assert got["no_timestamp"] == b"\n".join([echo, status, *body]) + b"\n\n"
    assert got["cut_at_line"] == b"\n".join([echo, status, stamp, body[0]]) + b"\n"
    assert got["joined_echoes"] == echo + b"\n" + msg

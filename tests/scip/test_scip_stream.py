"""MD/MS/ME streaming, reply timing and the 24-bit clock, on simulated time (docs/SCIP.md 2.12, 5).

These run without a pty or a wall clock: `Offline.run(until)` steps the device from event to
event, so the times below are exact simulated instants.
"""

import pytest

from emulators.scip.codec import TIMER_MODULO, parse_reply

P_UTM, P_URG = 0.025, 0.1


def messages(out):
    return [(t, parse_reply(d)) for t, d in out]


def test_md_ack_then_counted_scans(offline):
    o = offline("UTM-30LX")
    assert o.ask(b"MD0000108001003") == b"MD0000108001003\n00P\n\n"
    assert o.dev.streaming and o.dev.laser_on and o.dev.remaining_scans == 3
    got = messages(o.run(until=0.2))
    assert [t for t, _ in got] == pytest.approx([P_UTM, 2 * P_UTM, 3 * P_UTM])
    # The echo carries the remaining scans, N-1 down to 00 (docs/SCIP.md 2.12, VERIFIED for N=1).
    assert [r.echo for _, r in got] == [b"MD0000108001002", b"MD0000108001001", b"MD0000108001000"]
    assert {r.status for _, r in got} == {b"99"}
    assert [r.timestamp for _, r in got] == [0, 25, 50]  # the timer at each sweep's step 0
    assert all(len(r.data(3)) == 1081 and len(r.lines) == 1 + 51 for _, r in got)
    assert not o.dev.streaming and not o.dev.laser_on  # off again after the count


def test_scan_framing_bytes(offline):
    o = offline("UTM-30LX")
    o.ask(b"MD0540054001001")
    (_, raw), = o.run(until=0.1)
    # echo with remaining 00, 99b, timestamp + sum, one 3-character value + sum, empty line.
    lines = raw.split(b"\n")
    assert lines[:2] == [b"MD0540054001000", b"99b"]
    assert len(lines[2]) == 5 and len(lines[3]) == 4 and lines[4:] == [b"", b""]


def test_unlimited_stream_keeps_00_until_qt(offline):
    o = offline("UTM-30LX")
    o.ask(b"MS0000108001000")
    got = messages(o.run(until=0.26))
    assert len(got) == 10 and {r.echo for _, r in got} == {b"MS0000108001000"}
    assert o.dev.remaining_scans == 0 and o.dev.streaming
    assert o.ask(b"QT") == b"QT\n00P\n\n"
    assert o.run(until=1.0) == [] and not o.dev.laser_on


@pytest.mark.parametrize("skip", [1, 2, 9])
def test_interval_skips_scans(offline, skip):
    o = offline("UTM-30LX")
    o.ask(b"MD05400540%02d%d04" % (1, skip))
    got = messages(o.run(until=2.0))
    times = [t for t, _ in got]
    gap = (skip + 1) * P_UTM
    assert times == pytest.approx([P_UTM + k * gap for k in range(4)])
    assert [r.timestamp for _, r in got] == [round(k * gap * 1000) for k in range(4)]


def test_faithful_replies_on_scan_boundaries(offline):
    for model, period in (("UTM-30LX", P_UTM), ("URG-04LX-UG01", P_URG)):
        o = offline(model, instant=False)
        o.run(until=0.3 * period)
        o.dev.feed(b"VV\n")
        assert o.run(until=0.99 * period) == []
        (t, _), = o.run(until=1.5 * period)
        assert t == pytest.approx(period)  # about one scan period after the command


def test_faithful_qt_follows_the_scan_in_flight(offline):
    o = offline("UTM-30LX", instant=False)
    o.dev.feed(b"MD0000108001000\n")
    o.run(until=0.03)  # ack at 0.025, first scan due at 0.05
    o.dev.feed(b"QT\n")
    got = messages(o.run(until=0.2))
    assert [(r.echo, r.status) for _, r in got] == [(b"MD0000108001000", b"99"), (b"QT", b"00")]


def test_time_adjust_replies_in_a_millisecond(offline):
    o = offline("UTM-30LX", instant=False)
    o.dev.feed(b"TM0\n")
    o.run(until=0.025)
    o.dev.feed(b"TM1\n", 0.03)
    (t, raw), = o.run(until=0.04)
    assert t == pytest.approx(0.031) and parse_reply(raw).timestamp == 31


def test_timer_wraps_at_24_bits(offline):
    o = offline("UTM-30LX", time_offset_ms=TIMER_MODULO - 30)
    o.ask(b"MD0540054001003")
    stamps = [r.timestamp for _, r in messages(o.run(until=0.1))]
    assert stamps == [TIMER_MODULO - 30, TIMER_MODULO - 5, 20]


def test_rs_resets_the_timer(offline):
    o = offline("UTM-30LX")
    o.run(until=5.0)
    o.ask(b"TM0")
    assert parse_reply(o.ask(b"TM1")).timestamp == 5000
    o.ask(b"RS")
    assert o.dev.time_adjust  # RS does not leave TM mode (docs/SCIP.md 2.5)
    o.run(until=5.5)
    assert parse_reply(o.ask(b"TM1")).timestamp == 500


def test_scan_timestamps_advance_every_scan(offline):
    o = offline("URG-04LX")
    o.ask(b"SCIP2.0")
    o.ask(b"MD0044072501000")
    stamps = [r.timestamp for _, r in messages(o.run(until=1.05))]
    assert len(stamps) == 10 and set(b - a for a, b in zip(stamps, stamps[1:], strict=False)) == {100}


def test_me_sends_distance_and_intensity(offline):
    o = offline("UTM-30LX")
    o.ask(b"ME0000108001001")
    (_, raw), = o.run(until=0.1)
    r = parse_reply(raw)
    assert r.echo == b"ME0000108001000" and len(r.data(3)) == 2 * 1081
    assert len(r.lines) == 1 + 102  # 6486 characters = 101 x 64 + 22 (docs/SCIP.md 2.12)


def test_new_md_replaces_the_stream(offline):
    o = offline("UTM-30LX")
    o.ask(b"MD0000108001000")
    o.run(until=0.06)
    o.ask(b"MD0000000101002")
    got = messages(o.run(until=0.2))
    assert [r.echo for _, r in got] == [b"MD0000000101001", b"MD0000000101000"]


def test_tagged_md_keeps_its_tag_in_each_scan(offline):
    o = offline("UTM-30LX")
    o.ask(b"MD0000000101002;abc")
    got = messages(o.run(until=0.2))
    assert [r.echo for _, r in got] == [b"MD0000000101001;abc", b"MD0000000101000;abc"]


def test_scan_hook_is_called_after_each_scan(offline):
    seen = []
    o = offline("UTM-30LX", on_scan_written=lambda dev, t: seen.append((dev.scans_sent, t)))
    o.ask(b"MD0000108001002")
    o.run(until=0.2)
    assert seen == [(1, pytest.approx(0.025)), (2, pytest.approx(0.05))]


@pytest.mark.parametrize("ending", [b"\n", b"\r", b"\r\n"])
def test_line_endings_nuls_and_empty_lines(offline, ending):
    o = offline("UTM-30LX")
    o.dev.feed(b"\0" + ending + b"Q\0T" + ending + ending + b"B")
    o.dev.feed(b"M" + ending)
    assert b"".join(d for _, d in o.out) == b"QT\n00P\n\nBM\n00P\n\n"


def test_ii_time_is_the_scan_clock(offline):
    o = offline("UTM-30LX", time_offset_ms=0x4991D0)
    o.ask(b"MD0540054001002")
    last = messages(o.run(until=0.06))[-1][1].timestamp  # the sweep from 25 ms to 50 ms
    o.run(until=0.0625)
    ii = o.ask(b"II").decode()
    assert int(ii.split("TIME:")[1][:6], 16) - last == 37  # 62 ms - 25 ms (docs/SCIP.md 3.4)


def test_hook_sees_the_revolution_just_written(offline):
    seen = []

    def hook(dev, t):
        dist, _ = dev.sampler.last
        seen.append(dist[540:542].copy())

    o = offline("UTM-30LX", on_scan_written=hook)
    o.ask(b"MD0540054101002")
    got = messages(o.run(until=0.1))
    assert [list(s) for s in seen] == [list(r.data(3)) for _, r in got]

"""A scanner whose output goes through the emitter (as in realtime runs) streams as it does
through the loop: every scan whole, its sums right, in order, and the stream stops on QT."""

from __future__ import annotations

from emulators.scip.codec import parse_reply


def test_a_paced_stream_arrives_whole_and_in_order(scip, client):
    dev, runner = scip("UTM-30LX", paced=True)
    c = client(dev.port.path)
    assert c.reply(b"MD0000108001005").status == b"00"
    stamps = []
    for left in range(4, -1, -1):
        r = parse_reply(c.read_message())  # checks every line's sum (docs/SCIP.md 1.2)
        assert r.echo == b"MD00001080010%02d" % left and r.status == b"99"
        stamps.append(r.lines[0])
    assert len(set(stamps)) == 5 and stamps == sorted(stamps)
    assert c.silent_for(0.1), "a counted stream sent more than it was asked for"
    assert c.reply(b"QT").status == b"00"
    assert runner.call(lambda: dev.port.dropped_bytes) == 0

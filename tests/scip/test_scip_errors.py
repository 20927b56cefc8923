"""Every error status of docs/SCIP.md 1.4 and 2 for malformed or out-of-range commands, and the
device staying usable after each."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scip_helpers import Offline

from emulators.scip.codec import frame, parse_reply

UTM, URG = "UTM-30LX", "URG-04LX"

CASES = [
    # generic (docs/SCIP.md 1.4)
    (UTM, [], b"X", b"0F"),
    (UTM, [], b"XX", b"0E"),
    (UTM, [], b"SCIP2.0", b"0E"),
    (UTM, [], b"ND0000108001000", b"0E"),  # multi-echo: not on these models (pitfall 11)
    (UTM, [], b"DB02", b"0E"),
    (URG, [], b"ME0044072501001", b"0E"),  # ME/GE are UTM-only
    (URG, [], b"GE0044072501", b"0E"),
    (UTM, [], b"VV;" + b"a" * 17, b"0G"),
    (UTM, [], b"VV;a-b", b"0H"),
    (UTM, [], b"QT;tag\x01", b"0H"),
    (UTM, [], b"VV1", b"0D"),
    (UTM, [], b"BMX", b"0D"),
    (UTM, [], b"GD000010800101", b"0D"),
    (UTM, [], b"MD00001080010000", b"0D"),
    (UTM, [], b"GD00001080", b"0C"),
    (UTM, [], b"MD000010800100", b"0C"),
    (UTM, [], b"TM", b"0C"),
    (UTM, [], b"SS12", b"0C"),
    (UTM, [], b"CR", b"0C"),
    (UTM, [], b"HS", b"0C"),
    # BM (2.3)
    (UTM, [b"BM"], b"BM", b"02"),
    # TM (2.6)
    (UTM, [], b"TM3", b"01"),
    (UTM, [b"TM0"], b"TM0", b"02"),
    (UTM, [], b"TM2", b"03"),
    (UTM, [], b"TM1", b"04"),
    (UTM, [b"TM0"], b"QT", b"0E"),  # urg_library then sends TM2 (pitfall 2)
    (UTM, [b"TM0"], b"BM", b"0E"),
    (UTM, [b"TM0"], b"MD0000108001000", b"0E"),
    # SS (2.7)
    (UTM, [], b"SSabcdef", b"01"),
    (UTM, [], b"SS123456", b"02"),
    (UTM, [], b"SS115200", b"03"),
    (URG, [], b"SS250000", b"04"),
    (URG, [], b"SS019200", b"03"),
    # CR (2.8)
    (UTM, [], b"CR00", b"04"),  # VERIFIED CR00 -> 04T
    (URG, [], b"CR00", b"03"),  # VERIFIED CR00 -> 03S
    (URG, [], b"CRab", b"01"),
    (URG, [], b"CR50", b"02"),
    (URG, [b"CR05"], b"CR05", b"03"),
    # HS (2.9)
    (URG, [], b"HS1", b"03"),
    (UTM, [], b"HS2", b"01"),
    (UTM, [], b"HS0", b"02"),
    (UTM, [b"HS1"], b"HS1", b"02"),
    # GD / GS (2.11)
    (UTM, [], b"GD0000108001", b"10"),
    (UTM, [b"BM"], b"GDab00108001", b"01"),
    (UTM, [b"BM"], b"GD0000108x01", b"02"),
    (UTM, [b"BM"], b"GD000010800a", b"03"),
    (UTM, [b"BM"], b"GD0000108101", b"04"),
    (URG, [b"BM"], b"GS0000076901", b"04"),
    (UTM, [b"BM"], b"GD0100005001", b"05"),
    # MD / MS / ME (2.12)
    (UTM, [], b"MDab00108001000", b"01"),
    (UTM, [], b"MD0000ab0001000", b"02"),
    (UTM, [], b"MD00001080ab000", b"03"),
    (UTM, [], b"MS000010810100", b"0C"),
    (UTM, [], b"MS0000108101000", b"04"),
    (UTM, [], b"ME0100005001001", b"05"),
    (UTM, [], b"MD0000108001x00", b"06"),
    (UTM, [], b"MD00001080010x0", b"07"),
]


@pytest.mark.parametrize(("model", "setup", "cmd", "status"), CASES)
def test_error_status(offline, model, setup, cmd, status):
    o = offline(model)
    if model == URG:
        o.ask(b"SCIP2.0")
    for s in setup:
        assert parse_reply(o.ask(s)).status == b"00", s
    reply = o.ask(cmd)
    assert reply == frame(cmd, status), reply
    # ... and the device still answers (TM mode keeps refusing QT by design: leave it first).
    o.ask(b"TM2")
    assert o.ask(b"QT") == b"QT\n00P\n\n"


def test_tagged_command_is_echoed_whole(offline):
    o = offline(UTM)
    assert o.ask(b"BM;hello 1.2_+@") == b"BM;hello 1.2_+@\n00P\n\n"


def test_error_state_answers_with_its_code(offline):
    o = offline(UTM)
    o.dev.faults.enter_error(52)
    o.run(until=0.001)
    assert o.ask(b"BM") == frame(b"BM", b"01")
    assert o.ask(b"GD0000108001") == frame(b"GD0000108001", b"52")
    assert o.ask(b"MD0000108001000") == frame(b"MD0000108001000", b"52")
    assert b"STAT:Abnormal state, error 52;" in o.ask(b"II")
    assert o.ask(b"QT") == b"QT\n00P\n\n"


def test_successful_settings(offline):
    o = offline(URG)
    o.ask(b"SCIP2.0")
    assert o.ask(b"SS115200") == b"SS115200\n00P\n\n"
    assert b"SBPS:115200[bps];" in o.ask(b"II")
    assert o.ask(b"CR05") == b"CR05\n00P\n\n"
    assert o.ask(b"CR99") == b"CR99\n00P\n\n"
    assert o.ask(b"RS") == b"RS\n00P\n\n"
    assert b"SBPS:19200[bps]<-Default setting by user;" in o.ask(b"II")


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200) | st.lists(st.sampled_from(
    [b"MD", b"GD", b"0", b"1", b"9", b";", b"\n", b"\r", b"\0", b"QT", b"BM", b"TM", b"a"]),
    max_size=60).map(b"".join))
def test_any_bytes_give_well_formed_replies(data):
    o = Offline("UTM-30LX")
    try:
        o.dev.feed(data)
        o.run(until=0.2)
        out = b"".join(d for _, d in o.out)
        while out:
            end = out.index(b"\n\n") + 2
            parse_reply(out[:end])
            out = out[end:]
    finally:
        o.close()

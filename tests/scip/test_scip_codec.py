"""The wire format against the worked examples and real captured bytes of docs/SCIP.md 1 and 2."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from emulators.scip import codec


@pytest.mark.parametrize(
    ("value", "chars", "text"),
    [(1234, 2, b"CB"), (5432, 3, b"1Dh"), (16_000_000, 4, b"m2@0")],  # docs/SCIP.md 1.3
)
def test_worked_encoding_examples(value, chars, text):
    assert codec.encode(value, chars) == text
    assert codec.decode(text) == value


@pytest.mark.parametrize(
    ("text", "ms"),
    [(b"BI9Y", 4_821_609), (b"JUGn", 0x6A55FE), (b"<Sfk", 3_292_603)],  # captured timestamps
)
def test_captured_timestamps(text, ms):
    assert codec.decode(text) == ms
    assert codec.timestamp_line(ms)[:4] == text


def test_captured_timestamp_line_sum():
    assert codec.timestamp_line(3_292_603) == b"<SfkP"  # UXM TM1 reply (docs/SCIP.md 2.6)


# Every status line of docs/SCIP.md 1.2, as listed there.
STATUS_TABLE = "00P 99b 01Q 02R 03S 04T 05U 06V 07W 0Aa 0Bb 0Cc 0Dd 0Ee 0Ff 0Gg 0Hh 0Ii 0Ll 0Mm 10Q 98a"


@pytest.mark.parametrize("line", STATUS_TABLE.split())
def test_status_line_table(line):
    assert codec.status_line(line[:2].encode()) == line.encode()


@pytest.mark.parametrize(
    "line",
    [
        # URG-04LX GD data line and the UTM ME scan head (docs/SCIP.md 2.11, 2.12).
        b"06806806706105m05m05h05c05c05c05`05]05Z05W05W05U05S05O05S05P05P0_",
        b"00]0LA00`0Kd00a0L000b0KB00a0Kc00b0K@00h0KR00h0K^00h0Jm00h0KG00g07",
        b"Jn00f0Jo00g0K400f0J[00f0JJ00m0Je00m0J\\00i0J?00i0Ic00e0Io00d0Ii00[",
        b"6b06b06c06c06c06d06c06e06f06e06c06e06e06e06f06j06j06j06h06h06em",
    ],
)
def test_captured_data_line_sums(line):
    assert codec.checksum(line[:-1]) == line[-1:]


@pytest.mark.parametrize(
    ("key", "value", "line"),
    [
        ("DMIN", "23", b"DMIN:23;7"),
        ("AFRT", "540", b"AFRT:540;0"),
        ("SCAN", "2400", b"SCAN:2400;U"),
        ("SCSP", "Initial(2400[rpm])<-Default setting by user",
         b"SCSP:Initial(2400[rpm])<-Default setting by user;1"),
        ("TIME", "4991D0", b"TIME:4991D0;d"),
    ],
)
def test_info_line_sum_excludes_semicolon(key, value, line):
    assert codec.info_line(key, value) == line


@given(st.integers(0, 4095), st.integers(0, 262143), st.integers(0, (1 << 24) - 1))
def test_encode_round_trips(a, b, c):
    for v, n in ((a, 2), (b, 3), (c, 4)):
        assert codec.decode(codec.encode(v, n)) == v
        assert len(codec.encode(v, n)) == n


@given(st.lists(st.integers(0, 262143), max_size=300), st.sampled_from([2, 3, 4]))
def test_array_encoding_matches_scalar(values, chars):
    values = [v % (1 << (6 * chars)) for v in values]
    data = codec.encode_array(np.array(values, dtype=np.int64), chars)
    assert data == b"".join(codec.encode(v, chars) for v in values)
    assert list(codec.decode_array(data, chars)) == values


def test_encode_rejects_values_that_do_not_fit():
    with pytest.raises(ValueError):
        codec.encode(4096, 2)


@pytest.mark.parametrize(("n", "lengths"), [(2046, [65] * 31 + [63]), (128, [65, 65]), (1, [2])])
def test_data_lines_are_64_characters_plus_sum(n, lengths):
    payload = bytes(0x30 + (i % 64) for i in range(n))
    lines = codec.data_lines(payload)
    assert [len(x) for x in lines] == lengths  # no extra line after an exact multiple of 64
    assert b"".join(x[:-1] for x in lines) == payload
    assert all(codec.checksum(x[:-1]) == x[-1:] for x in lines)


def test_frame_and_parse_round_trip():
    raw = codec.frame(b"TM1", b"00", [codec.timestamp_line(3_292_603)])
    assert raw == b"TM1\n00P\n<SfkP\n\n"
    r = codec.parse_reply(raw)
    assert (r.echo, r.status, r.timestamp) == (b"TM1", b"00", 3_292_603)


@pytest.mark.parametrize(
    "raw",
    [b"QT\n00P\n", b"QT\n00Q\n\n", b"QT\n0\n\n", b"GD\n00P\n009HR\n\n", b"VV\n00P\nVEND:x;0\n\n"],
)
def test_parse_rejects_malformed(raw):
    with pytest.raises(codec.ReplyError):
        codec.parse_reply(raw)


@pytest.mark.parametrize(
    ("tag", "status"),
    [(b"", None), (b"a.b_c+d@e 09", None), (b"x" * 16, None), (b"x" * 17, b"0G"), (b"a-b", b"0H")],
)
def test_tag_rules(tag, status):
    assert codec.tag_error(tag) == status


@given(st.binary(max_size=400))
def test_a_data_block_is_the_data_lines_joined(payload):
    assert codec.data_block(payload) == b"".join(x + codec.LF for x in codec.data_lines(payload))

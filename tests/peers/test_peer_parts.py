"""The peers' own pieces on plain data: the SCIP scan parser, the scan geometry, the link string.

Scan bytes are made with the emulator's codec (the peer's client shares no code with it), so the
parser is checked against the same framing the device sends: docs/SCIP.md 1.2 and 2.12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from emulators.scip import codec
from examples.peers.mavlink_out import LinkError, serial_path
from examples.peers.scan_geometry import (
    Deskew,
    floor_height,
    predicted_motion,
    rotation_between,
    scan_points,
    wall_direction,
)
from examples.peers.scip_client import Geometry, ScanParser, TimestampUnwrapper, checksum

ECHO = b"MD0000108001000"
STEPS = 1081
GEOM = Geometry(23, 60000, 1440, 0, 1080, 540, 2400)


def scan_msg(ms: int, ranges: np.ndarray) -> bytes:
    """One MD scan message as the device frames it."""
    data = codec.encode_array(ranges, 3)
    return codec.frame(ECHO, b"99", [codec.timestamp_line(ms), *codec.data_lines(data)])


def ranges(k: int) -> np.ndarray:
    return (1000 + 7 * k + np.arange(STEPS)) % 30000


def parse(data: bytes, chunk: int | None = None) -> tuple[list, ScanParser]:
    p = ScanParser(ECHO, 0, 1080)
    out = []
    step = chunk or len(data)
    for i in range(0, len(data), step):
        out.extend(p.feed(data[i:i + step]))
    return out, p


def test_checksum_matches_the_notes():
    # docs/SCIP.md 1.2: "00P", "99b"; PP lines sum the text before ';'.
    assert checksum(b"00") == ord("P") and checksum(b"99") == ord("b")
    assert checksum(b"DMIN:23") == ord("7") and checksum(b"AFRT:540") == ord("0")


def test_scans_decode_in_any_chunking():
    stream = codec.frame(ECHO, b"00") + scan_msg(1000, ranges(0)) + scan_msg(1025, ranges(1))
    for chunk in (None, 1, 7, 64, 65):
        scans, p = parse(stream, chunk)
        assert [s.stamp_ms for s in scans] == [1000, 1025]
        assert np.array_equal(scans[1].ranges_mm, ranges(1))
        assert p.dropped == 0


def test_bad_sum_is_dropped():
    bad = bytearray(scan_msg(1025, ranges(1)))
    i = bad.index(b"\n", 30) + 10  # inside a data line
    bad[i] = bad[i] + 1 if bad[i] < 0x6F else bad[i] - 1
    scans, p = parse(scan_msg(1000, ranges(0)) + bytes(bad) + scan_msg(1050, ranges(2)))
    assert [s.stamp_ms for s in scans] == [1000, 1050] and p.dropped == 1


def test_torn_scan_resynchronises_at_the_next_echo():
    torn = scan_msg(1025, ranges(1))[:400]  # stops mid data line, no empty line
    scans, p = parse(scan_msg(1000, ranges(0)) + torn + scan_msg(1050, ranges(2)))
    assert [s.stamp_ms for s in scans] == [1000, 1050] and p.dropped == 1


def test_short_scan_and_garbage_are_dropped():
    short = codec.frame(ECHO, b"99", [codec.timestamp_line(1025),
                                      *codec.data_lines(codec.encode_array(ranges(1)[:-1], 3))])
    noise = b"\x00\xff#%\nMD00\n\n99b\n"
    scans, p = parse(scan_msg(1000, ranges(0)) + short + noise + scan_msg(1050, ranges(2)))
    assert [s.stamp_ms for s in scans] == [1000, 1050] and p.dropped == 1


def test_error_status_drops_the_message():
    scans, p = parse(codec.frame(ECHO, b"50") + scan_msg(1000, ranges(0)))
    assert len(scans) == 1 and p.dropped == 1


def test_timestamp_unwraps_across_24_bits():
    u = TimestampUnwrapper()
    top = (1 << 24) - 10
    assert [u(top), u(top + 5), u(15), u(40)] == [top, top + 5, top + 25, top + 50]


def room_scan(yaw: float, noise_m: float = 0.03, seed: int = 0) -> np.ndarray:
    """Ranges (mm) of an 8 m x 6 m room seen from (3, 2.5) at heading `yaw`."""
    a = GEOM.angles(0, 1080) + yaw
    c, s = np.cos(a), np.sin(a)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (8 - 3) / c, np.where(c < 0, -3 / c, np.inf))
        ty = np.where(s > 0, (6 - 2.5) / s, np.where(s < 0, -2.5 / s, np.inf))
    r = np.minimum(tx, ty) + np.random.default_rng(seed).normal(0, noise_m, a.shape)
    return np.rint(r * 1000)


@pytest.mark.parametrize("yaw_deg", [0.0, 12.0, -30.0, 44.0, 100.0, -170.0])
def test_wall_direction_is_the_grid_seen_from_the_scanner(yaw_deg):
    pts = scan_points(room_scan(math.radians(yaw_deg)), GEOM.angles(0, 1080), GEOM)
    got = math.degrees(wall_direction(pts, 90.0))
    want = math.degrees(math.remainder(-math.radians(yaw_deg), math.pi / 2))
    assert abs(math.remainder(math.radians(got - want), math.pi / 2)) < math.radians(0.5)
    assert -45.0 < got <= 45.0


def test_scan_points_drop_error_codes():
    mm = np.full(STEPS, 2000.0)
    mm[:10] = 5  # codes below DMIN are errors, not ranges
    pts = scan_points(mm, GEOM.angles(0, 1080), GEOM)
    assert len(pts) == STEPS - 10
    assert np.allclose(np.hypot(pts[:, 0], pts[:, 1]), 2.0)


def test_serial_link_strings():
    assert serial_path("serial:/tmp/x/ttyS1:921600") == ("/tmp/x/ttyS1", 921600)
    assert serial_path("serial:///dev/ttyS1:57600") == ("/dev/ttyS1", 57600)
    assert serial_path("/dev/ttyACM0") == ("/dev/ttyACM0", 921600)
    with pytest.raises(LinkError):
        serial_path("udpin:0.0.0.0:14540")


@pytest.mark.parametrize("turn_deg", [0.0, 4.0, -9.0, 20.0])
def test_rotation_between_finds_the_turn(turn_deg):
    a = room_scan(math.radians(10.0))
    b = room_scan(math.radians(10.0 + turn_deg), seed=2)
    assert rotation_between(a, b, GEOM) == pytest.approx(math.radians(turn_deg), abs=1e-9)


def test_predicted_motion_takes_the_hint_only_when_it_disagrees():
    cv = np.eye(4)
    cv[0, 3] = 0.02
    assert predicted_motion(cv, None) is cv
    assert predicted_motion(cv, math.radians(2.0)) is cv  # within HINT_OVERRIDE_DEG
    out = predicted_motion(cv, math.radians(-10.0))
    assert math.degrees(math.atan2(out[1, 0], out[0, 0])) == pytest.approx(-10.0)
    assert out[0, 3] == 0.02


def wall_distance(points: np.ndarray) -> np.ndarray:
    """How far scanner-frame points (scanner at (3, 2.5), heading 0) lie from room_scan's walls."""
    x, y = points[:, 0] + 3.0, points[:, 1] + 2.5
    return np.min(np.abs([x, x - 8.0, y, y - 6.0]), axis=0)


def test_deskew_undoes_a_turn_during_the_sweep():
    rate = math.radians(90.0)  # rad/s, a fast spin
    desk = Deskew(GEOM, np.arange(0, 1081))
    # Each step sees the room from the heading the scanner has reached by then (0 at the front).
    a = GEOM.angles(0, 1080)
    bent = np.array([room_scan(rate * dt, noise_m=0.0)[k] for k, dt in enumerate(desk.beam_dt)])
    for t_ms in range(0, 201, 25):
        desk.update(t_ms, rate * t_ms / 1000.0)
    assert desk.turn_rate == pytest.approx(rate)
    raw = scan_points(bent, a, GEOM)
    fixed = desk.apply(raw, desk.beam_dt)
    assert wall_distance(raw).max() > 0.03  # the ends of the sweep, +-9 ms from the front
    assert wall_distance(fixed).max() < 0.002


def test_floor_height_from_the_beams_below():
    g = Geometry(20, 5600, 1024, 44, 725, 384, 600)  # URG-04LX
    a = g.angles(44, 725)
    with np.errstate(divide="ignore"):
        mm = np.where(np.cos(a) > 0.1, 1000.0 * 0.85 / np.cos(a), 0.0)  # floor 0.85 m below
    assert floor_height(mm, a, g) == pytest.approx(0.80, abs=0.002)
    assert floor_height(np.zeros_like(mm), a, g) is None

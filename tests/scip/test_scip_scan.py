"""Scan data: the full-range GD reply, beam times and angles, noise, error codes, clustering and
the 2-character and intensity encodings (docs/SCIP.md 2.11, 2.12, 5)."""

import dataclasses

import numpy as np
import pytest

from emulators.scip.codec import decode_array, parse_reply
from emulators.scip.models import URG_04LX, UTM_30LX, RangeNoise
from emulators.scip.scan import cluster

NO_NOISE = RangeNoise(knee_m=1.0, sigma_near_m=0.0, sigma_far_m=0.0)


class Recorder:
    """A range source that returns `fn(times, angles)` and remembers what it was asked."""

    def __init__(self, fn) -> None:
        self.fn = fn
        self.calls: list[tuple[np.ndarray, np.ndarray]] = []

    def cast(self, times, angles):
        self.calls.append((np.array(times), np.array(angles)))
        return self.fn(np.asarray(times), np.asarray(angles))


def flat(r_m: float):
    return Recorder(lambda t, a: (np.full(a.shape, r_m), np.zeros(a.shape, bool)))


def test_full_range_urg_gd_reply_is_2134_bytes(offline):
    o = offline("URG-04LX")
    o.ask(b"SCIP2.0")
    o.ask(b"BM")
    o.run(until=1.0)
    raw = o.ask(b"GD0044072501")
    assert len(raw) == 2134  # docs/SCIP.md 2.11: confirmed by three independent sources
    lines = raw.split(b"\n")
    assert [len(x) for x in lines[:3]] == [12, 3, 5]
    assert [len(x) for x in lines[3:34]] == [65] * 31 and len(lines[34]) == 63
    assert lines[35:] == [b"", b""]
    r = parse_reply(raw)
    assert len(r.data(3)) == 682


def test_beam_times_and_angles(offline):
    src = flat(2.0)
    o = offline(UTM_30LX, source=src)
    o.ask(b"MD0000108001001")
    o.run(until=0.1)
    times, angles = src.calls[0]
    assert len(angles) == 1081
    # Step i of a sweep starting at t0 is acquired at t0 + (i / ARES) * period.
    assert times[0] == pytest.approx(0.0) and times[540] == pytest.approx(540 / 1440 * 0.025)
    assert angles[0] == pytest.approx(-540 * 2 * np.pi / 1440)
    assert angles[540] == pytest.approx(0.0) and angles[1080] == pytest.approx(3 * np.pi / 4)


def test_noise_is_seeded_and_about_the_model_sigma(offline):
    def ranges(seed):
        o = offline(UTM_30LX, source=flat(5.0), seed=seed)
        o.ask(b"BM")
        o.run(until=0.1)
        return parse_reply(o.ask(b"GD0000108001")).data(3)

    a, b, c = ranges(1), ranges(1), ranges(2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert abs(a.mean() - 5000) < 5 and 25 < a.std() < 35  # 30 mm up to 10 m


def test_urg_far_noise_is_one_percent(offline):
    o = offline(URG_04LX, source=flat(4.0))
    o.ask(b"SCIP2.0")
    o.ask(b"BM")
    o.run(until=0.3)
    d = parse_reply(o.ask(b"GD0044072501")).data(3)
    assert 30 < d.std() < 50


def test_error_codes(offline):
    # Steps in quarters: no return, too near, beyond DMAX, weak.
    def fn(t, a):
        r = np.full(a.shape, 3.0)
        weak = np.zeros(a.shape, bool)
        r[:100], r[100:200], r[200:300] = np.inf, 0.005, 100.0
        weak[300:400] = True
        return r, weak

    for model, codes in ((UTM_30LX, (1, 2, 4, 5)), (URG_04LX, (0, 6, 0, 1))):
        m = dataclasses.replace(model, noise=NO_NOISE, starts_scip11=False)
        o = offline(m, source=Recorder(fn))
        o.ask(b"BM")
        o.run(until=0.3)
        d = parse_reply(o.ask(b"GD%04d%04d01" % (m.amin, m.amax))).data(3)
        assert set(d[:100]) == {codes[0]} and set(d[100:200]) == {codes[1]}
        assert set(d[200:300]) == {codes[2]} and set(d[300:400]) == {codes[3]}
        assert set(d[400:]) == {3000}


def test_urg_steps_outside_amin_amax_are_non_measurable(offline):
    m = dataclasses.replace(URG_04LX, noise=NO_NOISE, starts_scip11=False)
    o = offline(m, source=flat(1.0))
    o.ask(b"BM")
    o.run(until=0.3)
    d = parse_reply(o.ask(b"GD0000076801")).data(3)  # Player's fixed range (docs/SCIP.md 6.6)
    assert len(d) == 769
    assert set(d[:44]) == {19} and set(d[726:]) == {19} and set(d[44:726]) == {1000}


def test_cluster_takes_minimum_non_error_value():
    d = np.array([500, 2, 400, 7, 8, 9, 300, 100, 50], dtype=np.int64)
    i = np.arange(9, dtype=np.int64) * 10
    out_d, out_i = cluster(d, i, 3, dmin=20)
    assert list(out_d) == [400, 7, 50]  # an all-error group keeps its first code
    assert list(out_i) == [20, 30, 80]
    out_d, _ = cluster(d[:8], i[:8], 3, dmin=20)
    assert list(out_d) == [400, 7, 100]  # a partial last group is sent ([SIM]: ceil)


@pytest.mark.parametrize(("size", "n"), [(0, 1081), (1, 1081), (2, 541), (3, 361), (99, 11)])
def test_cluster_counts(offline, size, n):
    o = offline("UTM-30LX")
    o.ask(b"BM")
    o.run(until=0.1)
    assert len(parse_reply(o.ask(b"GD00001080%02d" % size)).data(3)) == n


def test_gs_clips_to_4095_and_ge_interleaves_intensity(offline):
    m = dataclasses.replace(UTM_30LX, noise=NO_NOISE)
    o = offline(m, source=flat(12.0))
    o.ask(b"BM")
    o.run(until=0.1)
    assert set(parse_reply(o.ask(b"GS0000108001")).data(2)) == {4095}
    ge = parse_reply(o.ask(b"GE0540054101"))
    values = decode_array(b"".join(ge.lines[1:]), 3)
    assert len(values) == 4 and values[0] == 12000 and values[2] == 12000 and values[1] > 0

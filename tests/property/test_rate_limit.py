"""The alpha/2 limit of rotation tracking, black box through the emulated devices.

Hypothesis draws yaw profiles (steps between frames, ramps, oscillations) for a short hover at
10 Hz and 40 Hz and alpha 90 and 45. While every rotation between two processed frames stays
below alpha/2 (minus a margin) the heading error stays small; a step beyond alpha/2 (plus a
margin) is reported by the judge as aliasing by a multiple of alpha, at the step's time.
"""

import dataclasses
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from harness.fixtures import ORTHONAV, find_scenario
from harness.run import RunOptions, run_scenario
from harness.scenario import Spin

SCENARIO = Path(__file__).parent / "data" / "spin_short.toml"
MARGIN_DEG = 8.0
PERIOD_S = 0.025  # the UTM-30LX's revolution: sweeps start on multiples of it
HOVER_FROM_S = 3.5  # after take-off (1 s of ground, 0.6 s climb, 1 s settle) with slack
HOVER_TO_S = 8.0

pytestmark = [pytest.mark.e2e, pytest.mark.skipif(not ORTHONAV.exists(), reason="orthonav not built")]


def _dead_zone(t: float) -> float:
    """A time in the blind part of a revolution (the last quarter, behind the scanner), so a
    step rotates the vehicle between two sweeps and bends none."""
    return (math.floor(t / PERIOD_S) + 1) * PERIOD_S - 0.003


@st.composite
def below(draw: st.DrawFn, rate_hz: float, alpha: float) -> dict:
    """A profile whose rotation between processed frames stays below alpha/2 - margin."""
    limit = alpha / 2 - MARGIN_DEG
    # Ramps and oscillations at rates that also keep one sweep's own distortion small.
    max_rate = min(limit * rate_hz, 120.0)
    segments = [[0.0, 0.0]]
    t = 0.0
    for _ in range(draw(st.integers(1, 4))):
        t += draw(st.floats(0.4, 1.2))
        kind = draw(st.sampled_from(["ramp", "oscillation"]))
        if kind == "ramp":
            segments.append([t, draw(st.floats(-max_rate, max_rate))])
        else:
            amp, period = draw(st.floats(10.0, max_rate)), draw(st.floats(0.4, 1.0))
            for k in range(8):
                segments.append([t + k * period / 8, amp * math.sin(2 * math.pi * k / 8)])
            t += period
    segments.append([t + 0.5, 0.0])
    steps = []
    if draw(st.booleans()):
        steps.append((_dead_zone(HOVER_FROM_S + draw(st.floats(0.2, 3.0))),
                      draw(st.floats(-limit, limit))))
    return {"spin": segments, "steps": steps}


@st.composite
def above(draw: st.DrawFn, alpha: float) -> dict:
    """One step between two frames of more than alpha/2 + margin (and less than alpha - margin)."""
    size = draw(st.floats(alpha / 2 + MARGIN_DEG, alpha - MARGIN_DEG))
    sign = draw(st.sampled_from([-1.0, 1.0]))
    return {"spin": [[0.0, 0.0]], "steps": [(_dead_zone(HOVER_FROM_S + draw(st.floats(0.5, 2.0))), sign * size)]}


def _fly(profile: dict, rate_hz: float, alpha: float, tmp: Path):
    base = find_scenario(SCENARIO)
    devices = dataclasses.replace(base.devices, lidar_h=dataclasses.replace(base.devices.lidar_h, skip=0 if rate_hz == 40 else 3))
    faults = tuple({"kind": "force_yaw", "at_s": t, "delta_deg": d} for t, d in profile["steps"])
    sc = dataclasses.replace(
        base,
        spin=Spin(tuple((float(a), float(b)) for a, b in profile["spin"])),
        faults=faults,
        devices=devices,
        navigator=dataclasses.replace(base.navigator, alpha_deg=alpha),
        time_limit_s=HOVER_TO_S + 6.0,
    )
    return run_scenario(sc, RunOptions(out=tmp, quiet=True, golden=False))


# Each example is a whole flight (a second or two of wall time): shrinking would take minutes,
# and the failing profile is printed as it was drawn.
NO_SHRINK = [Phase.explicit, Phase.reuse, Phase.generate]
CASES = [(40.0, 90.0), (10.0, 90.0), (40.0, 45.0), (10.0, 45.0)]


@pytest.mark.parametrize(("rate_hz", "alpha"), CASES)
def test_below_half_alpha_the_heading_is_tracked(rate_hz, alpha, tmp_path_factory):
    @settings(max_examples=3, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True,
              phases=NO_SHRINK)
    @given(below(rate_hz, alpha))
    def check(profile):
        res = _fly(profile, rate_hz, alpha, tmp_path_factory.mktemp("below"))
        m = res.metrics
        assert m["aliasing"] is None, (profile, m["aliasing"])
        assert m["heading_max_deg"] < 4.0, (profile, m["heading_max_deg"])

    check()


@pytest.mark.parametrize(("rate_hz", "alpha"), CASES)
def test_beyond_half_alpha_the_judge_reports_aliasing(rate_hz, alpha, tmp_path_factory):
    @settings(max_examples=2, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True,
              phases=NO_SHRINK)
    @given(above(alpha))
    def check(profile):
        res = _fly(profile, rate_hz, alpha, tmp_path_factory.mktemp("above"))
        a = res.metrics["aliasing"]
        t_step, size = profile["steps"][0]
        assert a is not None, (profile, res.metrics["heading_max_deg"])
        # The estimate turns the short way: the error is one alpha, against the step's sign.
        assert a["multiple_of_alpha"] == (-1 if size > 0 else 1), (profile, a)
        assert abs(a["t_s"] - t_step) < 0.3, (profile, a)

    check()

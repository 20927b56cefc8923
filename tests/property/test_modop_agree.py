"""The paper's `%` (equation 2): the navigator's own operator against the harness's oracle, on the
same generated inputs (huge, tiny, negative and exactly-on-the-boundary values included)."""

import math
import struct
import subprocess
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harness.metrics import paper_mod

BIN = Path(__file__).parents[2] / "nav" / "target" / "release" / "paper_mod"
pytestmark = pytest.mark.skipif(not BIN.exists(), reason="navigator not built (make nav)")

bases = st.sampled_from([math.pi / 2, math.pi / 4, math.pi / 3, 90.0, 45.0, 1e-3, 2 * math.pi])
values = st.one_of(
    st.floats(min_value=-1e12, max_value=1e12, allow_nan=False),
    st.floats(min_value=-1e-12, max_value=1e-12, allow_nan=False),
    st.integers(min_value=-10**6, max_value=10**6).map(float),
)


def _hex(x: float) -> str:
    return struct.pack(">d", x).hex()


def _navigator(pairs: list[tuple[float, float]]) -> list[float]:
    text = "".join(f"{_hex(a)} {_hex(b)}\n" for a, b in pairs)
    out = subprocess.run([str(BIN)], input=text, capture_output=True, text=True, timeout=30, check=True).stdout
    return [struct.unpack(">d", bytes.fromhex(w))[0] for w in out.split()]


@st.composite
def cases(draw: st.DrawFn) -> list[tuple[float, float]]:
    pairs = []
    for _ in range(draw(st.integers(1, 40))):
        b = draw(bases)
        kind = draw(st.sampled_from(["any", "boundary", "multiple"]))
        k = draw(st.integers(-10**4, 10**4))
        if kind == "boundary":
            a = k * b + b / 2  # exactly half way between two multiples (as far as floats allow)
        elif kind == "multiple":
            a = k * b
        else:
            a = draw(values)
        pairs.append((a, b))
    return pairs


@settings(max_examples=60, deadline=None)
@given(cases())
def test_navigator_and_oracle_agree(pairs):
    got = _navigator(pairs)
    assert len(got) == len(pairs)
    for (a, b), r in zip(pairs, got, strict=True):
        ref = float(paper_mod(a, b))
        assert -b / 2 < r <= b / 2, (a, b, r)
        # Congruent results: the same residue, up to the rounding a float of a's size carries.
        tol = 8 * math.ulp(max(abs(a), b))
        d = math.remainder(r - ref, b)
        assert abs(d) <= tol, (a, b, r, ref)
        if abs(a) < 1e6:
            assert abs(r - ref) <= tol or abs(abs(r - ref) - b) <= tol, (a, b, r, ref)


def test_boundary_goes_to_plus_half_in_both():
    pairs = [(45.0, 90.0), (-45.0, 90.0), (135.0, 90.0), (math.pi / 4, math.pi / 2)]
    got = _navigator(pairs)
    assert got[:3] == [45.0, 45.0, 45.0]
    assert got[3] == float(paper_mod(math.pi / 4, math.pi / 2)) == math.pi / 4

"""A revolution's error codes and intensities: the compiled kernel gives the numpy path's bit for
bit, for every scanner model, at the boundaries where the codes change."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emulators import compiled
from emulators.scip.models import MODELS
from emulators.scip.scan import ScanSampler

pytestmark = pytest.mark.skipif(not compiled.available(), reason="compiled kernels not built")


def _sampler(name: str) -> ScanSampler:
    return ScanSampler(MODELS[name], source=None, rng=np.random.default_rng(0))  # type: ignore[arg-type]


def _ranges(model_name: str) -> st.SearchStrategy[float]:
    m = MODELS[model_name]
    edges = [m.dmin / 1000.0, m.dmax / 1000.0, m.noise.knee_m, 0.0, -1.0]
    return (st.sampled_from([np.inf, -np.inf, np.nan, *edges])
            | st.sampled_from(edges).map(lambda e: e + 0.0004999)
            | st.floats(-2.0, 80.0, allow_nan=False))


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(sorted(MODELS)), st.data())
def test_codes_match_the_numpy_path(name: str, data: st.DataObject) -> None:
    sampler = _sampler(name)
    n = data.draw(st.integers(1, 300))
    r = np.array(data.draw(st.lists(_ranges(name), min_size=n, max_size=n)))
    weak = np.array(data.draw(st.lists(st.booleans(), min_size=n, max_size=n)))
    normal = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1))).normal(0.0, 1.0, n)
    normal[: n // 4] = 0.0  # no noise: the ranges land exactly on the edges above
    want = sampler._codes(r, weak, normal)
    got = compiled.scan_codes(sampler._compiled, r, weak, normal)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])


def test_half_millimetres_round_to_even_as_numpy_does() -> None:
    sampler = _sampler("UTM-30LX")
    r = np.array([1.0005, 1.0015, 2.0025, 0.5])
    zero = np.zeros(len(r))
    got = compiled.scan_codes(sampler._compiled, r, np.zeros(len(r), bool), zero)
    np.testing.assert_array_equal(got[0], sampler._codes(r, np.zeros(len(r), bool), zero)[0])

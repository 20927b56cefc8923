"""The estimator's plain-float forms (the outer loop's, every plant step) against its array forms."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from emulators.pixhawk.estimator import VisionEstimator


@given(st.lists(st.floats(-30, 30), min_size=6, max_size=6), st.floats(-4, 4),
       st.lists(st.floats(-2, 2), min_size=3, max_size=3), st.floats(-9, 9), st.floats(-9, 9))
def test_the_outer_loops_float_estimate_is_the_array_path_bit_for_bit(pv, delta, t_off, an, ae):
    # control_step uses the float forms every plant step; they must round as the array forms.
    est = VisionEstimator()
    est.delta, est.t_off = delta, np.array(t_off)
    p, v = np.array(pv[:3]), np.array(pv[3:])
    got_p, got_v = est.state_to_estimate(tuple(pv[:3]), tuple(pv[3:]))
    bits = lambda a: np.asarray(a, dtype=float).view(np.int64).tolist()  # noqa: E731
    assert bits(got_p) == bits(est.to_estimate(p)) and bits(got_v) == bits(est.vec_to_estimate(v))
    assert bits(est.acc_to_true(an, ae)) == bits(est.vec_to_true(np.array([an, ae, 0.0]))[:2])

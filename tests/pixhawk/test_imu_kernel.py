"""The accelerometer's reading computed by the compiled kernel (`streams.specific_force`)
against the numpy path (`specific_force_frd`), bit for bit, over attitudes through +-pi and
accelerations a flight and a fault see (zeros of both signs included); and the order in which
numpy's `r.T @ f` sums on this machine (BLAS's fused multiply-adds), which the kernel
reproduces, checked on its own, so a numpy that computes differently fails here, by name."""

from __future__ import annotations

import ctypes
import ctypes.util

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emulators import compiled
from emulators.pixhawk.streams import specific_force, specific_force_frd

pytestmark = pytest.mark.skipif(not compiled.available(), reason="compiled kernels not built")

_libm = ctypes.CDLL(ctypes.util.find_library("m"))
_libm.fma.restype = ctypes.c_double
_libm.fma.argtypes = [ctypes.c_double] * 3

value = st.one_of(st.sampled_from([0.0, -0.0, 1e-300, -1e-300]), st.floats(-40.0, 40.0))
angle = st.one_of(st.sampled_from([0.0, -0.0, np.pi, -np.pi]), st.floats(-3.5, 3.5))


def _bits(xs: list[float]) -> list[str]:
    return [float(x).hex() for x in xs]


@settings(max_examples=300, deadline=None)
@given(st.tuples(value, value, value), angle, angle, angle)
def test_the_kernel_reads_what_numpy_reads(acc, roll, pitch, yaw) -> None:
    want = specific_force_frd(np.array(acc), roll, pitch, yaw).tolist()
    assert _bits(specific_force(np.array(acc), roll, pitch, yaw)) == _bits(want)


def test_the_kernel_reads_what_numpy_reads_over_many_draws() -> None:
    rng = np.random.default_rng(7)
    for acc, (roll, pitch, yaw) in zip(rng.normal(0.0, 4.0, (5000, 3)),
                                       rng.uniform(-np.pi, np.pi, (5000, 3)), strict=True):
        want = specific_force_frd(acc, roll, pitch, yaw).tolist()
        assert _bits(specific_force(acc, roll, pitch, yaw)) == _bits(want)


def test_numpy_sums_a_transposed_matvec_from_zero_in_fused_multiply_adds() -> None:
    rng = np.random.default_rng(11)
    # Zeros of both signs and products that underflow to zero: where the order shows.
    zeros = [np.array([[0.0, -0.0, 1.0], [-0.0, -1.0, 0.0], [-0.0, 0.0, -0.0]]),
             np.array([[1.0, -2.6e-169, 0.0], [2.6e-169, 1.0, 0.0], [-0.0, 0.0, 1.0]])]
    for r in [*zeros, *rng.normal(0.0, 1.0, (2000, 3, 3))]:
        for f in (rng.normal(0.0, 5.0, 3), np.array([0.0, -0.0, 9.8]), np.array([-0.0] * 3),
                  np.array([0.0, -1e-300, 0.0])):
            got = (r.T @ f).tolist()
            rl, fl = r.tolist(), f.tolist()
            # gemv: each sum from zero in fused multiply-adds, then added to the zeroed output
            want = [_libm.fma(rl[2][j], fl[2], _libm.fma(rl[1][j], fl[1],
                                                         _libm.fma(rl[0][j], fl[0], 0.0))) + 0.0
                    for j in range(3)]
            assert _bits(got) == _bits(want)

"""The harness's compiled kernels (`kernels/`, a Rust cdylib with a C ABI), loaded through ctypes.

`make` builds the library (`make kernels`, run by every target that flies). Each kernel computes
what a numpy path beside its caller computes, bit for bit (tests compare them), at a fraction of
the cost: ray casting (`harness/kernel.py`) and a revolution's error codes
(`emulators/scip/scan.py`). Without the library the numpy paths are used; `HIL_KERNEL=numpy` asks
for them, and `HIL_KERNEL=require` makes a missing library an error instead (`make test` sets it,
so a broken build cannot pass unnoticed).
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np

ABI = 2
LIBRARY = (Path(__file__).resolve().parent.parent / "kernels" / "target" / "release"
           / "libhil_kernels.so")
_P = ctypes.c_void_p  # every array goes as its plain address (`ndarray.ctypes.data`)


class KernelError(RuntimeError):
    """The compiled kernels were required but cannot be used."""


def _load() -> ctypes.CDLL | None:
    wanted = os.environ.get("HIL_KERNEL", "auto")
    if wanted == "numpy":
        return None
    try:
        lib = ctypes.CDLL(str(LIBRARY))
        lib.hil_kernels_abi.restype = ctypes.c_uint32
        if lib.hil_kernels_abi() != ABI:
            raise OSError(f"ABI {lib.hil_kernels_abi()}, expected {ABI}: rebuild with `make kernels`")
    except OSError as e:
        if wanted == "require":
            raise KernelError(f"compiled kernels {LIBRARY} unusable ({e}); build them with "
                              "`make kernels` or set HIL_KERNEL=numpy") from e
        return None
    lib.hil_cast_rays.restype = None
    lib.hil_cast_rays.argtypes = [_P, ctypes.c_size_t, _P, _P, ctypes.c_double, _P, _P, _P]
    lib.hil_scan_codes.restype = None
    lib.hil_scan_codes.argtypes = [_P, ctypes.c_size_t, _P, _P, _P, _P, _P]
    return lib


LIB = _load()


def available() -> bool:
    """Whether the compiled kernels are loaded."""
    return LIB is not None


class ScanModel(ctypes.Structure):
    """A scanner model's noise and error codes as `hil_scan_codes` reads them."""

    _fields_ = [(name, ctypes.c_double) for name in (
        "sigma_near_m", "sigma_far_m", "far_fraction", "knee_m", "dmin", "dmax")] + [
        (name, ctypes.c_int64) for name in ("no_return", "too_near", "out_of_range", "weak")]


def scan_codes(model: ScanModel, range_m: np.ndarray, weak: np.ndarray,
               normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distance mm or error code, intensity) per beam, int64, as `ScanSampler.revolution`'s
    numpy path computes them."""
    assert LIB is not None, "check available() first"
    n = len(range_m)
    r = np.ascontiguousarray(range_m, dtype=np.float64)
    w = np.ascontiguousarray(weak, dtype=np.bool_)
    z = np.ascontiguousarray(normal, dtype=np.float64)
    if w.shape != (n,) or z.shape != (n,):
        raise ValueError("scan_codes: ranges, weak flags and draws must be 1-D of one length")
    dist = np.empty(n, dtype=np.int64)
    inten = np.empty(n, dtype=np.int64)
    LIB.hil_scan_codes(ctypes.addressof(model), n, r.ctypes.data, w.ctypes.data, z.ctypes.data,
                       dist.ctypes.data, inten.ctypes.data)
    return dist, inten

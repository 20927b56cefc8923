"""The compiled ray caster (`kernels/`, a Rust cdylib with a C ABI) loaded through ctypes.

`make` builds it (`make kernels`, run by every target that flies). It computes what the numpy
path in `harness/raycast.py` computes, bit for bit (tests/world/test_kernel.py compares them), at
a fraction of the cost. Without the library the numpy path is used; `HIL_KERNEL=numpy` asks for
it, and `HIL_KERNEL=require` makes a missing library an error instead (the test suite sets it so
a broken build cannot pass unnoticed).
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np

from harness.world.model import Material, World, WorldArrays

ABI = 1
LIBRARY = Path(__file__).resolve().parent.parent / "kernels" / "target" / "release" / "libhil_kernels.so"

_F64P = ctypes.POINTER(ctypes.c_double)
_I8P = ctypes.POINTER(ctypes.c_int8)


class KernelError(RuntimeError):
    """The compiled kernel was required but cannot be used."""


class _WorldC(ctypes.Structure):
    _fields_ = [
        ("n_walls", ctypes.c_size_t), ("wall_cols", _F64P), ("wall_mat", _I8P),
        ("n_boxes", ctypes.c_size_t), ("box_center", _F64P), ("box_half", _F64P),
        ("box_cs", _F64P), ("box_z", _F64P), ("box_corners", _F64P), ("box_mat", _I8P),
        ("n_pillars", ctypes.c_size_t), ("pil_center", _F64P), ("pil_radius", _F64P),
        ("pil_z", _F64P), ("pil_mat", _I8P),
        ("floor_m", ctypes.c_double), ("ceiling_m", ctypes.c_double),
        ("floor_mat", ctypes.c_int8), ("ceiling_mat", ctypes.c_int8), ("glass", ctypes.c_int8),
        ("dark", ctypes.c_int8), ("dark_max_range_m", ctypes.c_double),
    ]


class _Packed:
    """A world's arrays as the kernel reads them; holds the arrays the pointers point into."""

    def __init__(self, world: World, arr: WorldArrays) -> None:
        f64 = [np.ascontiguousarray(a, dtype=np.float64) for a in (
            np.concatenate(arr.wall_cols) if arr.wall_cols else np.empty(0),
            arr.box_center, arr.box_half, arr.box_cs, arr.box_z, arr.box_corners,
            arr.pil_center, arr.pil_radius, arr.pil_z)]
        i8 = [np.ascontiguousarray(a, dtype=np.int8) for a in (arr.wall_mat, arr.box_mat,
                                                                arr.pil_mat)]
        self._keep = (f64, i8)
        p = [a.ctypes.data_as(_F64P) for a in f64]
        m = [a.ctypes.data_as(_I8P) for a in i8]
        self.struct = _WorldC(
            len(arr.wall_seg), p[0], m[0], len(arr.box_center), p[1], p[2], p[3], p[4], p[5], m[1],
            len(arr.pil_center), p[6], p[7], p[8], m[2], world.floor_m, world.ceiling_m,
            int(world.floor_material), int(world.ceiling_material), int(Material.GLASS),
            int(Material.DARK), world.dark_max_range_m)
        self.address = ctypes.addressof(self.struct)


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
            raise KernelError(f"compiled ray caster {LIBRARY} unusable ({e}); build it with "
                              "`make kernels` or set HIL_KERNEL=numpy") from e
        return None
    lib.hil_cast_rays.restype = None
    # Plain addresses (`ndarray.ctypes.data`): cheaper per call than typed pointers.
    lib.hil_cast_rays.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                                  ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p,
                                  ctypes.c_void_p, ctypes.c_void_p]
    return lib


_LIB = _load()
_PACKED: dict[int, tuple[World, _Packed]] = {}


def available() -> bool:
    """Whether ray casting runs compiled."""
    return _LIB is not None


def cast(world: World, o: np.ndarray, d: np.ndarray,
         max_range_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(range, class, material) of rays from `o` along unit `d` (N, 3 each, float64, C order),
    as `harness.raycast._cast` computes them."""
    assert _LIB is not None, "check available() first"
    got = _PACKED.get(id(world))
    if got is None or got[0] is not world:
        if len(_PACKED) > 64:
            _PACKED.clear()
        got = (world, _Packed(world, world.arrays))
        _PACKED[id(world)] = got
    n = len(o)
    rng = np.empty(n)
    klass = np.empty(n, dtype=np.int8)
    mat = np.empty(n, dtype=np.int8)
    if o.dtype != np.float64 or d.dtype != np.float64 or o.shape != (n, 3) or d.shape != (n, 3):
        raise ValueError("rays: origins and directions must be float64 arrays of shape (N, 3)")
    _LIB.hil_cast_rays(got[1].address, n, o.ctypes.data, d.ctypes.data, float(max_range_m),
                       rng.ctypes.data, klass.ctypes.data, mat.ctypes.data)
    return rng, klass, mat

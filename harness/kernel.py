"""Ray casting compiled: a world packed for `hil_cast_rays` of the kernels library
(emulators/compiled.py), which computes what the numpy path in `harness/raycast.py` computes,
bit for bit (tests/world/test_kernel.py compares them), and for `hil_scan_revolution`, a whole
revolution cast and coded in one call (tests/world/test_revolution.py).
"""

from __future__ import annotations

import ctypes

import numpy as np

from emulators import compiled
from harness.world.model import Material, World, WorldArrays

_F64P = ctypes.POINTER(ctypes.c_double)
_I8P = ctypes.POINTER(ctypes.c_int8)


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

    def __deepcopy__(self, memo: dict) -> _Packed:
        return self  # read-only: a copied vehicle shares its world's packing


_PACKED: dict[int, tuple[World, _Packed]] = {}


def available() -> bool:
    """Whether ray casting runs compiled."""
    return compiled.available()


def _packed(world: World) -> _Packed:
    got = _PACKED.get(id(world))
    if got is None or got[0] is not world:
        if len(_PACKED) > 64:
            _PACKED.clear()
        got = (world, _Packed(world, world.arrays))
        _PACKED[id(world)] = got
    return got[1]


def clearance_world(world: World, radius: float, height: float) -> tuple[_Packed, float, float] | None:
    """`world` packed for the plant kernel's clearance test of a cylinder of `radius` and
    `height` (emulators/pixhawk/vehicle.py `clearance_world`; the packing's `address` is what
    the kernel reads, and holding it keeps the arrays alive), None without the kernels."""
    if not compiled.available():
        return None
    return _packed(world), float(radius), float(height)


def cast(world: World, o: np.ndarray, d: np.ndarray,
         max_range_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(range, class, material) of rays from `o` along unit `d` (N, 3 each, float64, C order),
    as `harness.raycast._cast` computes them."""
    assert compiled.LIB is not None, "check available() first"
    packed = _packed(world)
    n = len(o)
    rng = np.empty(n)
    klass = np.empty(n, dtype=np.int8)
    mat = np.empty(n, dtype=np.int8)
    if o.dtype != np.float64 or d.dtype != np.float64 or o.shape != (n, 3) or d.shape != (n, 3):
        raise ValueError("rays: origins and directions must be float64 arrays of shape (N, 3)")
    compiled.LIB.hil_cast_rays(packed.address, n, o.ctypes.data, d.ctypes.data, float(max_range_m),
                       rng.ctypes.data, klass.ctypes.data, mat.ctypes.data)
    return rng, klass, mat


def revolution(world: World, max_range_m: float, rows: np.ndarray, t0: float,
               offsets: np.ndarray, beams: np.ndarray, mount_z: float,
               model: compiled.ScanModel, normal: np.ndarray, dist: np.ndarray,
               inten: np.ndarray) -> None:
    """One revolution against `world` into `dist` and `inten` (`compiled.scan_revolution`,
    whose arguments these are): what `ScannerView.cast` and `compiled.scan_codes` give."""
    packed = _packed(world)  # held through the call: the kernel reads its arrays
    compiled.scan_revolution(packed.address, rows, t0, offsets, beams, mount_z, max_range_m,
                             model, normal, dist, inten)

"""The harness's compiled kernels (`kernels/`, a Rust cdylib with a C ABI), loaded through ctypes.

`make` builds the library (`make kernels`, run by every target that flies). Each kernel computes
what a numpy path beside its caller computes, bit for bit (tests compare them), at a fraction of
the cost: ray casting (`harness/kernel.py`) and the beams' geometry (`harness/raycast.py`), a
revolution's error codes (`emulators/scip/scan.py`), a whole revolution from the vehicle's
history to its codes in one call (`harness/raycast.py` `ScannerView.cast_revolution`), the
plant's steps with the autopilot's outer loop (`emulators/pixhawk/ahead.py`) and the
accelerometer's reading (`emulators/pixhawk/streams.py`). Without the library the numpy paths
are used; `HIL_KERNEL=numpy` asks for them, and `HIL_KERNEL=require` makes a missing library an
error instead (`make test` sets it, so a broken build cannot pass unnoticed).
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np

ABI = 6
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
    lib.hil_beam_geometry.restype = None
    lib.hil_beam_geometry.argtypes = [_P, ctypes.c_size_t, _P, ctypes.c_size_t, _P,
                                      ctypes.c_double, _P, _P]
    lib.hil_scan_revolution.restype = None
    lib.hil_scan_revolution.argtypes = [_P, _P, ctypes.c_size_t, ctypes.c_double, _P, _P,
                                        ctypes.c_size_t, ctypes.c_double, ctypes.c_double, _P, _P,
                                        _P, _P]
    lib.hil_py_hypot.restype = ctypes.c_double
    lib.hil_py_hypot.argtypes = [ctypes.c_double, ctypes.c_double]
    lib.hil_plant_run.restype = ctypes.c_size_t
    lib.hil_plant_run.argtypes = [_P, _P, _P, ctypes.c_double, ctypes.c_double, ctypes.c_size_t,
                                  _P]
    lib.hil_specific_force.restype = None
    lib.hil_specific_force.argtypes = [ctypes.c_double] * 6 + [_P]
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


def beam_geometry(rows: np.ndarray, times: np.ndarray, beams: np.ndarray,
                  mount_z: float) -> tuple[np.ndarray, np.ndarray]:
    """World origins and directions (N, 3) of beams at `times` along `beams` (body frame, (N,
    3)) from a scanner `mount_z` above the body origin, the pose interpolated from `rows` (the
    vehicle's recent history, (K, 7), K >= 2): `ScannerView.rays`'s numpy path, bit for bit."""
    assert LIB is not None, "check available() first"
    h = np.ascontiguousarray(rows, dtype=np.float64)
    t = np.ascontiguousarray(times, dtype=np.float64)
    b = np.ascontiguousarray(beams, dtype=np.float64)
    n = len(t)
    if h.ndim != 2 or h.shape[1] != 7 or len(h) < 2 or b.shape != (n, 3):
        raise ValueError("beam_geometry: rows (K >= 2, 7), times (N,) and beams (N, 3) expected")
    origins, dirs = np.empty((n, 3)), np.empty((n, 3))
    LIB.hil_beam_geometry(h.ctypes.data, len(h), t.ctypes.data, n, b.ctypes.data, mount_z,
                          origins.ctypes.data, dirs.ctypes.data)
    return origins, dirs


def _plain(a: object, dtype: type, shape: tuple[int, ...]) -> bool:
    """Whether `a` is a C-ordered array of `dtype` and `shape` (-1: any length), so that the
    kernel may read or write it at its address."""
    return (isinstance(a, np.ndarray) and a.dtype == dtype and a.flags.c_contiguous
            and a.ndim == len(shape) and all(w in (-1, g) for w, g in zip(shape, a.shape, strict=True)))


def _refuse(what: str, arrays: dict[str, tuple[object, type, tuple[int, ...]]]) -> None:
    """Raise naming the first of `arrays` the kernel cannot take, and what it wanted; nothing
    if it can take them all."""
    for name, (a, dtype, shape) in arrays.items():
        if not _plain(a, dtype, shape):
            got = f"{a.dtype} {a.shape}" if isinstance(a, np.ndarray) else type(a).__name__
            want = "(" + ", ".join("any" if w < 0 else str(w) for w in shape) + ")"
            raise ValueError(f"{what}: {name} must be a C-ordered {np.dtype(dtype)} array of "
                             f"shape {want}, not {got}")


def scan_revolution(world: int, rows: np.ndarray, t0: float, offsets: np.ndarray,
                    beams: np.ndarray, mount_z: float, max_range_m: float, model: ScanModel,
                    normal: np.ndarray, dist: np.ndarray, inten: np.ndarray) -> None:
    """One revolution's distances (mm or error codes) and intensities into the first len(offsets)
    places of `dist` and `inten` (int64): beam i at `t0 + offsets[i]` along `beams[i]` (body
    frame, (N, 3)) from a scanner `mount_z` above the body origin, the pose interpolated from
    `rows` ((K, 7), K >= 2), cast against the packed world at address `world`
    (harness/kernel.py) up to `max_range_m`, its noise `normal[i]`: what `beam_geometry`, the
    directions' normalization of `cast_rays`, the cast and `scan_codes` give, bit for bit."""
    assert LIB is not None, "check available() first"
    n = len(offsets)
    _refuse("scan_revolution", {
        "rows": (rows, np.float64, (-1, 7)), "offsets": (offsets, np.float64, (n,)),
        "beams": (beams, np.float64, (n, 3)), "the draws": (normal, np.float64, (n,)),
        "dist": (dist, np.int64, (-1,)), "inten": (inten, np.int64, (-1,))})
    if len(rows) < 2 or min(len(dist), len(inten)) < n:
        raise ValueError(f"scan_revolution: {len(rows)} history rows (2 or more wanted) or "
                         f"outputs of {len(dist)} and {len(inten)} for {n} beams")
    LIB.hil_scan_revolution(world, rows.ctypes.data, len(rows), t0, offsets.ctypes.data,
                            beams.ctypes.data, n, mount_z, max_range_m, ctypes.addressof(model),
                            normal.ctypes.data, dist.ctypes.data, inten.ctypes.data)


_D3 = ctypes.c_double * 3


def specific_force(acc: list[float], roll: float, pitch: float, yaw: float) -> list[float]:
    """The accelerometer's reading (FRD) for the world acceleration `acc` (ENU) at an attitude:
    `streams.specific_force_frd`'s numpy path, bit for bit, at a tenth of its cost."""
    assert LIB is not None, "check available() first"
    out = _D3()
    LIB.hil_specific_force(acc[0], acc[1], acc[2], roll, pitch, yaw, out)
    return list(out)


class PlantC(ctypes.Structure):
    """What `hil_plant_run` holds fixed over its steps (kernels/src/plant.rs `PlantC`)."""

    _fields_ = [(name, ctypes.c_double) for name in (
        "dt", "t0", "tilt_tau_s", "tilt_max_rad", "thrust_tau_s", "vz_gain", "vz_int_gain",
        "az_max", "yaw_tau_s", "yaw_rate_max", "drag_per_s", "thrust_frac")] + [
        ("wind", _D3), ("ground_z", ctypes.c_double),
        ("sp_pos", _D3), ("sp_vel", _D3), ("sp_acc", _D3)] + [
        (name, ctypes.c_double) for name in (
            "sp_yaw", "sp_yaw_rate", "xy_p", "xy_cruise", "xy_vel_max", "xy_vel_p_acc",
            "xy_vel_i_acc", "amax", "z_p", "z_vel_max_up", "z_vel_max_dn", "delta")] + [
        ("t_off", _D3), ("check_offboard", ctypes.c_uint8), ("last_sp", ctypes.c_double),
        ("loss_t", ctypes.c_double), ("check_fresh", ctypes.c_uint8),
        ("last_fused", ctypes.c_double)]


class StateC(ctypes.Structure):
    """The state `hil_plant_run` steps on (kernels/src/plant.rs `StateC`)."""

    _fields_ = [("steps", ctypes.c_int64), ("t", ctypes.c_double), ("pos", _D3),
                ("vel", _D3), ("acc", _D3)] + [
        (name, ctypes.c_double) for name in ("roll", "pitch", "yaw")] + [
        ("rates", _D3)] + [(name, ctypes.c_double) for name in (
            "az_actual", "on_ground", "landed", "vz_int")] + [
        ("vel_int", ctypes.c_double * 2), ("yaw_sp", ctypes.c_double),
        ("has_yaw_sp", ctypes.c_double)]


PLANT_ROW = 29  # figures per step (kernels/src/lib.rs PLANT_ROW)


def plant_run(plant: PlantC, state: StateC, world: int | None, radius: float, height: float,
              max_steps: int) -> np.ndarray:
    """Up to `max_steps` steps (kernels/src/lib.rs `hil_plant_run`): one row of figures per
    step taken, `state` moved to the last."""
    assert LIB is not None, "check available() first"
    rows = np.empty((max_steps, PLANT_ROW))
    n = LIB.hil_plant_run(ctypes.addressof(plant), ctypes.addressof(state), world, radius,
                          height, max_steps, rows.ctypes.data)
    return rows[:n]

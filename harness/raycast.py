"""3-D ray casting of many beams at once, and the range source the scanner emulators call.

`cast_rays` intersects N rays with every wall (vertical rectangle), box (rotated, with a z
range), pillar (vertical cylinder with caps), the floor and the ceiling, and returns the true
range (inf for no return) with a return class per beam. Glass is transparent (the beam goes on);
a dark surface gives a weak return beyond the world's `dark_max_range_m`.

Broadphase: the beams of one scan start within a few centimetres of each other, so every
primitive subtends an azimuth interval seen from their mean origin (widened by the origins'
spread). Beams are sorted by azimuth and each primitive is tested only against the beams inside
its interval, which keeps a 1081-beam scan of a 200-wall building to a few thousand pair tests.
The filter is exact: a beam whose plan direction lies outside the interval cannot reach it.

Of two primitives at exactly the same range on one beam, the one listed last in the world wins
(walls, then boxes, then pillars), whichever beams the broadphase paired them with.

`harness/kernel.py` runs `_cast` compiled when the library is built (the same operations, bit for
bit); the numpy functions below are what it is checked against, and the fallback. With the
library, `ScannerView.cast_revolution` does a scanner's whole revolution (the beams' times,
their geometry, the cast and the codes) in one kernel call.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from emulators import compiled
from emulators.scip.scan import Sweep
from harness import kernel
from harness.frames import Mount, rpy_matrices
from harness.world.model import Material, World, WorldArrays

RETURN, WEAK, NONE = 0, 1, 2  # return classes
EPS = 1e-9
CHUNK = 4096  # rays per broadphase batch
TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class RayHits:
    """Per beam: range in metres (inf: no return), class (RETURN/WEAK/NONE), material (-1: none)."""

    range_m: np.ndarray
    klass: np.ndarray
    material: np.ndarray


def cast_rays(world: World, origins: np.ndarray, directions: np.ndarray,
              max_range_m: float = np.inf) -> RayHits:
    """Cast rays from `origins` (N, 3) along `directions` (N, 3, any length) in world ENU."""
    o = np.asarray(origins, dtype=float).reshape(-1, 3)
    d = np.asarray(directions, dtype=float).reshape(-1, 3)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    if len(o) <= CHUNK:
        return _cast(world, o, d, max_range_m)
    # many rays from scattered origins: cast them in spatially sorted chunks so that the
    # broadphase stays tight and the pair arrays stay small
    order = np.lexsort((o[:, 1], np.floor(o[:, 0])))
    out = RayHits(np.empty(len(o)), np.empty(len(o), dtype=np.int8),
                  np.empty(len(o), dtype=np.int8))
    for idx in np.array_split(order, -(-len(o) // CHUNK)):
        part = _cast(world, o[idx], d[idx], max_range_m)
        out.range_m[idx], out.klass[idx], out.material[idx] = (part.range_m, part.klass,
                                                               part.material)
    return out


def _cast(world: World, o: np.ndarray, d: np.ndarray, max_range_m: float) -> RayHits:
    n = len(o)
    if n == 0:
        return RayHits(np.empty(0), np.empty(0, dtype=np.int8), np.empty(0, dtype=np.int8))
    if kernel.available():
        return RayHits(*kernel.cast(world, np.ascontiguousarray(o), np.ascontiguousarray(d),
                                    max_range_m))
    return _cast_numpy(world, o, d, max_range_m)


def _cast_numpy(world: World, o: np.ndarray, d: np.ndarray, max_range_m: float) -> RayHits:
    n = len(o)
    best = np.full(n, np.inf)
    mat = np.full(n, -1, dtype=np.int8)
    cands_t: list[np.ndarray] = []
    cands_b: list[np.ndarray] = []
    cands_m: list[np.ndarray] = []

    def offer(b: np.ndarray, t: np.ndarray, m: np.ndarray) -> None:
        ok = np.isfinite(t) & (m != Material.GLASS)
        cands_b.append(b[ok])
        cands_t.append(t[ok])
        cands_m.append(m[ok])

    with np.errstate(all="ignore"):
        dz = d[:, 2]
        if world.floor_material != Material.GLASS:
            t = np.where(dz < -EPS, (world.floor_m - o[:, 2]) / dz, np.inf)
            t[t <= EPS] = np.inf
            best = np.minimum(best, t)
            mat[np.isfinite(t) & (t == best)] = world.floor_material
        if world.ceiling_material != Material.GLASS:
            t = np.where(dz > EPS, (world.ceiling_m - o[:, 2]) / dz, np.inf)
            t[t <= EPS] = np.inf
            closer = t < best
            best = np.where(closer, t, best)
            mat[closer] = world.ceiling_material

        arr = world.arrays
        broad = _Broadphase(o, d)
        cols = tuple(np.ascontiguousarray(c) for c in (*o.T, *d.T))
        if len(arr.wall_seg):
            w, b = broad.pairs(*_wall_intervals(arr.wall_seg, broad))
            offer(b, _hit_walls(arr, w, tuple(np.take(c, b) for c in cols)), arr.wall_mat[w])
        if len(arr.box_center):
            k, b = broad.pairs(*_box_intervals(arr, broad))
            offer(b, _hit_boxes(arr, k, _take(o, b), _take(d, b)), arr.box_mat[k])
        if len(arr.pil_center):
            k, b = broad.pairs(*_pillar_intervals(arr, broad))
            offer(b, _hit_pillars(arr, k, _take(o, b), _take(d, b)), arr.pil_mat[k])

    if cands_b:
        cb = np.concatenate(cands_b)
        ct = np.concatenate(cands_t)
        cm = np.concatenate(cands_m)
        prim_best = np.full(n, np.inf)
        np.minimum.at(prim_best, cb, ct)
        win = ct == prim_best[cb]
        closer = prim_best < best
        best = np.where(closer, prim_best, best)
        upd = closer[cb] & win
        mat[cb[upd]] = cm[upd]

    best[best > max_range_m] = np.inf
    mat[~np.isfinite(best)] = -1
    klass = np.full(n, RETURN, dtype=np.int8)
    klass[(mat == Material.DARK) & (best > world.dark_max_range_m)] = WEAK
    klass[~np.isfinite(best)] = NONE
    return RayHits(best, klass, mat)


class _Broadphase:
    """Beams sorted by plan azimuth, seen from their mean origin."""

    def __init__(self, o: np.ndarray, d: np.ndarray) -> None:
        self.c = o[:, :2].mean(axis=0)
        self.spread = float(np.sqrt(((o[:, :2] - self.c) ** 2).sum(1).max())) + 1e-9
        phi = np.arctan2(d[:, 1], d[:, 0])
        self.order = np.argsort(phi, kind="stable")
        self.phi = phi[self.order]
        self.n = len(phi)

    def pad(self, dist: np.ndarray) -> np.ndarray:
        """Angular widening for primitives at plan distance `dist`; inf means all beams."""
        return np.where(dist > self.spread * 1.001,
                        np.arcsin(np.minimum(self.spread / np.maximum(dist, 1e-300), 1.0)) + 1e-9,
                        np.inf)

    def pairs(self, lo: np.ndarray, width: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(primitive, beam) index pairs with the beam's azimuth in [lo, lo + width]."""
        full = ~(width < TWO_PI)
        lo = np.where(full, -np.pi, np.mod(lo + np.pi, TWO_PI) - np.pi)
        hi = np.where(full, np.pi, lo + width)
        s1 = np.searchsorted(self.phi, lo, "left")
        e1 = np.searchsorted(self.phi, np.minimum(hi, np.pi), "right")
        e1[full] = self.n
        s1[full] = 0
        e2 = np.where(hi > np.pi, np.searchsorted(self.phi, hi - TWO_PI, "right"), 0)
        e2[full] = 0
        # Both ranges of one primitive side by side, primitives in order: a beam meets its
        # primitives in the world's order, which decides ties (see the module's opening).
        p = np.repeat(np.arange(len(lo)), 2)
        start = np.stack([s1, np.zeros_like(e2)], axis=1).ravel()
        count = np.maximum(np.stack([e1 - s1, e2], axis=1).ravel(), 0)
        total = int(count.sum())
        prim_idx = np.repeat(p, count)
        first = np.repeat(start - (np.cumsum(count) - count), count)
        pos = first + np.arange(total)
        return prim_idx, self.order[pos]


def _take(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    # np.take along axis 0 is ~10x faster than a[idx] for row gathers of 2-D arrays
    return np.take(a, idx, axis=0)


def _angle(v: np.ndarray) -> np.ndarray:
    return np.arctan2(v[..., 1], v[..., 0])


def _wall_intervals(seg: np.ndarray, broad: _Broadphase) -> tuple[np.ndarray, np.ndarray]:
    a, b = seg[:, :2] - broad.c, seg[:, 2:] - broad.c
    a0, a1 = _angle(a), _angle(b)
    delta = np.mod(a1 - a0 + np.pi, TWO_PI) - np.pi
    ab = b - a
    s = np.clip(-(a * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-300), 0.0, 1.0)
    dist = np.hypot(*(a + s[:, None] * ab).T)
    pad = broad.pad(dist)
    return a0 + np.minimum(delta, 0.0) - pad, np.abs(delta) + 2 * pad


def _box_intervals(arr: WorldArrays, broad: _Broadphase) -> tuple[np.ndarray, np.ndarray]:
    rel_c = arr.box_center - broad.c
    ref = _angle(rel_c)
    rel = np.mod(_angle(arr.box_corners - broad.c) - ref[:, None] + np.pi, TWO_PI) - np.pi
    cs = arr.box_cs
    u = np.abs(cs[:, 0] * rel_c[:, 0] + cs[:, 1] * rel_c[:, 1]) - arr.box_half[:, 0]
    v = np.abs(-cs[:, 1] * rel_c[:, 0] + cs[:, 0] * rel_c[:, 1]) - arr.box_half[:, 1]
    dist = np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0))
    pad = broad.pad(dist)
    return ref + rel.min(1) - pad, rel.max(1) - rel.min(1) + 2 * pad


def _pillar_intervals(arr: WorldArrays, broad: _Broadphase) -> tuple[np.ndarray, np.ndarray]:
    rel = arr.pil_center - broad.c
    r = np.hypot(rel[:, 0], rel[:, 1])
    dist = r - arr.pil_radius
    half = np.arcsin(np.minimum(arr.pil_radius / np.maximum(r, 1e-300), 1.0))
    pad = broad.pad(dist)
    return _angle(rel) - half - pad, 2 * half + 2 * pad


def _hit_walls(arr: WorldArrays, w: np.ndarray, cols: tuple[np.ndarray, ...]) -> np.ndarray:
    # 1-D gathers and column arithmetic: 2-D row gathers cost several times more here
    x0, y0, ex, ey, zb, zt = (np.take(c, w) for c in arr.wall_cols)
    ox, oy, oz, dx, dy, dz = cols
    qx, qy = x0 - ox, y0 - oy
    denom = dx * ey - dy * ex
    t = (qx * ey - qy * ex) / denom
    s = (qx * dy - qy * dx) / denom
    z = oz + t * dz
    ok = (t > EPS) & (s >= 0.0) & (s <= 1.0) & (z >= zb) & (z <= zt)
    return np.where(ok, t, np.inf)


def _hit_boxes(arr: WorldArrays, k: np.ndarray, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    cs, center = _take(arr.box_cs, k), _take(arr.box_center, k)
    c, s = cs[:, 0], cs[:, 1]
    rx, ry = o[:, 0] - center[:, 0], o[:, 1] - center[:, 1]
    ou, ov = c * rx + s * ry, -s * rx + c * ry
    du, dv = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    half = _take(arr.box_half, k)
    zr = _take(arr.box_z, k)
    t_near = np.full(len(k), -np.inf)
    t_far = np.full(len(k), np.inf)
    for org, dirn, lo, hi in ((ou, du, -half[:, 0], half[:, 0]), (ov, dv, -half[:, 1], half[:, 1]),
                              (o[:, 2], d[:, 2], zr[:, 0], zr[:, 1])):
        dirn = np.where(np.abs(dirn) < 1e-15, 1e-15, dirn)
        t1, t2 = (lo - org) / dirn, (hi - org) / dirn
        t_near = np.maximum(t_near, np.minimum(t1, t2))
        t_far = np.minimum(t_far, np.maximum(t1, t2))
    return np.where((t_near <= t_far) & (t_near > EPS), t_near, np.inf)


def _hit_pillars(arr: WorldArrays, k: np.ndarray, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    center = _take(arr.pil_center, k)
    cx, cy = center[:, 0], center[:, 1]
    r = arr.pil_radius[k]
    zr = _take(arr.pil_z, k)
    rx, ry = o[:, 0] - cx, o[:, 1] - cy
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    bq = rx * d[:, 0] + ry * d[:, 1]
    cq = rx * rx + ry * ry - r * r
    disc = bq * bq - a * cq
    t = (-bq - np.sqrt(disc)) / a
    z = o[:, 2] + t * d[:, 2]
    side = np.where((a > 1e-18) & (disc >= 0) & (t > EPS) & (z >= zr[:, 0]) & (z <= zr[:, 1]),
                    t, np.inf)
    best = side
    for zc, wanted in ((zr[:, 1], d[:, 2] < 0), (zr[:, 0], d[:, 2] > 0)):
        tc = (zc - o[:, 2]) / d[:, 2]
        px, py = rx + tc * d[:, 0], ry + tc * d[:, 1]
        inside = px * px + py * py <= r * r
        best = np.minimum(best, np.where(wanted & (tc > EPS) & inside, tc, np.inf))
    return best


PoseFn = Callable[[np.ndarray], np.ndarray]


class ScannerView:
    """What one mounted scanner sees: the range source the SCIP emulator calls.

    `pose_at(times) -> (N, 6)` gives the vehicle pose x, y, z, roll, pitch, yaw (world ENU, body
    FLU, radians, R = Rz Ry Rx) at each beam's acquisition time, so a fast yaw bends the scan
    and a tilted airframe tilts the beams.
    """

    def __init__(self, world: World, mount: Mount, pose_at: PoseFn,
                 max_range_m: float = np.inf,
                 pose_rows: Callable[[float], np.ndarray | None] | None = None) -> None:
        self.world = world
        self.mount = mount
        self.pose_at = pose_at
        # The history `pose_at` interpolates (Vehicle.recent_rows): with it, and a scanner on
        # the body's vertical axis, the compiled kernels compute the beams (`_compiled_rays`).
        self.pose_rows = pose_rows if compiled.available() else None
        self.max_range_m = max_range_m
        self._rot = mount.rotation()
        self._pos = np.asarray(mount.position, dtype=float)
        # (angles, their directions in the body frame, the rotation they were made with)
        self._beams: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @staticmethod
    def fixed(world: World, mount: Mount, pose: tuple[float, ...]) -> ScannerView:
        """A view from a vehicle held still at `pose` (x, y, z, roll, pitch, yaw)."""
        p = np.asarray(pose, dtype=float).reshape(6)
        return ScannerView(world, mount, lambda t: np.broadcast_to(p, (len(t), 6)))

    def _body_beams(self, angles: np.ndarray) -> np.ndarray:
        """The beams' directions (N, 3) in the body frame for `angles` (rad, 1-D)."""
        cached = self._beams
        if (cached is not None and cached[2] is self._rot and cached[0].shape == angles.shape
                and np.array_equal(cached[0], angles)):
            return cached[1]  # a scanner asks for the same angles every revolution
        beam_s = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
        beam_b = beam_s @ self._rot.T
        self._beams = (angles.copy(), beam_b, self._rot)
        return beam_b

    def _history(self, t_lo: float) -> np.ndarray | None:
        """The history rows from `t_lo` on when the compiled geometry applies: a history to
        interpolate, and the scanner on the body's vertical axis."""
        if self.pose_rows is None or self._pos[0] != 0.0 or self._pos[1] != 0.0:
            return None
        return self.pose_rows(t_lo)

    def rays(self, times: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World origins and unit directions (N, 3) of beams at `angles` (rad) and `times` (s)."""
        angles = np.asarray(angles, dtype=float).ravel()
        times = np.asarray(times, dtype=float)
        if times.shape != angles.shape:  # one time for every beam, or a time per beam already
            times = np.broadcast_to(times, angles.shape)
        beam_b = self._body_beams(angles)
        rows = self._history(float(times.min())) if len(times) else None
        if rows is not None:
            return compiled.beam_geometry(rows, times, beam_b, float(self._pos[2]))
        pose = np.asarray(self.pose_at(times), dtype=float).reshape(-1, 6)
        rb = rpy_matrices(pose[:, 3], pose[:, 4], pose[:, 5])
        dirs = np.einsum("nij,nj->ni", rb, beam_b)
        origins = pose[:, :3] + rb @ self._pos
        return origins, dirs

    def cast(self, times: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(range_m with inf for no return, weak) for beams at `angles` (rad) and `times` (s)."""
        origins, dirs = self.rays(times, angles)
        hits = cast_rays(self.world, origins, dirs, self.max_range_m)
        return hits.range_m, hits.klass == WEAK

    def cast_revolution(self, sweep: Sweep, t0: float, normal: np.ndarray, dist: np.ndarray,
                        inten: np.ndarray) -> bool:
        """A whole revolution in one kernel call (`emulators.scip.scan.RevolutionSource`): the
        beams' times, their geometry from the history, the cast and the codes, what `cast` and
        the sampler's codes give bit for bit. False, nothing written, where the compiled
        geometry does not apply (`rays` then takes the other path too)."""
        if not len(sweep.offsets):
            return False
        rows = self._history(float(t0 + sweep.offsets[0]))  # the sweep's earliest time
        if rows is None:
            return False
        kernel.revolution(self.world, self.max_range_m, rows, t0, sweep.offsets,
                          self._body_beams(sweep.angles), float(self._pos[2]), sweep.codes,
                          normal, dist[sweep.first:], inten[sweep.first:])
        return True

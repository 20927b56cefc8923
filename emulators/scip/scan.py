"""One revolution of the scanner: beam times and angles, the range source, noise, error codes,
clustering and the encoded data lines of a GD/GS/GE or MD/MS/ME reply.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from emulators import compiled
from emulators.scip import codec
from emulators.scip.models import ScannerModel
from emulators.scip.room import RangeSource

S_CEILING = 4095  # the largest 2-character value (GS/MS; docs/SCIP.md 1.3, 5)


@dataclass(frozen=True)
class Sweep:
    """What a revolution is made of, whatever its start: the measured steps' angles (rad), each
    one's time after the start (s), the model's noise and codes for the compiled kernels, and
    where the measured steps begin in the full-length arrays (AMIN)."""

    angles: np.ndarray
    offsets: np.ndarray
    codes: compiled.ScanModel
    first: int


class RevolutionSource(Protocol):
    """A range source that can cast and code a whole revolution in one call (the harness's view
    of its world does, with the compiled kernels)."""

    def cast_revolution(self, sweep: Sweep, t0: float, normal: np.ndarray, dist: np.ndarray,
                        inten: np.ndarray) -> bool:
        """Write the distances and intensities of the sweep that starts at `t0` into `dist` and
        `inten` from `sweep.first` on, `normal` the noise draws (one per measured step), as
        `cast` and the codes would give them, and say True; or write nothing and say False."""
        ...


class ScanSampler:
    """Measures whole revolutions on demand and caches the last few (GD and MD share them)."""

    def __init__(self, model: ScannerModel, source: RangeSource, rng: np.random.Generator) -> None:
        self.model = model
        self.source = source
        self.rng = rng
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        # The newest revolution measured (the harness records it beside the bytes).
        self.last: tuple[np.ndarray, np.ndarray] | None = None
        steps = np.arange(model.last_step + 1)
        # Which steps measure (AMIN..AMAX) and their angles; the harness reads both per scan.
        self.measurable = (steps >= model.amin) & (steps <= model.amax)
        self._steps = steps[self.measurable]
        self.angles = (self._steps - model.afrt) * (2.0 * np.pi / model.ares)
        self._offsets = (self._steps / model.ares) * model.period_s  # step i at t0 + offset
        n, c = model.noise, model.errors
        self._compiled = compiled.ScanModel(
            n.sigma_near_m, n.sigma_far_m, n.far_fraction, n.knee_m, model.dmin, model.dmax,
            c.no_return, c.too_near, c.out_of_range, c.weak) if compiled.available() else None
        # What a source that casts and codes a whole revolution in one call is handed, and its
        # method (`RevolutionSource`); None: the source's `cast`, then the codes here.
        self.sweep = (Sweep(self.angles, self._offsets, self._compiled, int(self._steps[0]))
                      if self._compiled is not None and len(self._steps) else None)
        fused = getattr(source, "cast_revolution", None)
        self._fused = fused if self.sweep is not None and callable(fused) else None

    def revolution(self, t0: float) -> tuple[np.ndarray, np.ndarray]:
        """Distances (mm, error codes below DMIN) and intensities for steps 0..last_step of the
        sweep that starts at `t0`: step i is acquired at t0 + (i / ARES) * period."""
        hit = self._cache.get(t0)
        if hit is not None:
            self.last = hit  # so `on_scan_written` always sees the scan just written
            return hit
        m = self.model
        full_d = np.full(m.last_step + 1, m.errors.unmeasurable, dtype=np.int64)
        full_i = np.zeros(m.last_step + 1, dtype=np.int64)
        normal, done = None, False
        if self._fused is not None:
            # Drawn before the cast, which takes nothing from this generator: the same stream.
            normal = self.rng.normal(0.0, 1.0, len(self._steps))
            done = self._fused(self.sweep, t0, normal, full_d, full_i)
        if not done:
            self._measure(t0, normal, full_d, full_i)
        if len(self._cache) > 4:
            self._cache.pop(next(iter(self._cache)))
        self._cache[t0] = (full_d, full_i)
        self.last = (full_d, full_i)
        return full_d, full_i

    def _measure(self, t0: float, normal: np.ndarray | None, full_d: np.ndarray,
                 full_i: np.ndarray) -> None:
        """The revolution from the source's `cast`, coded into the full-length arrays: the path
        `cast_revolution` does in one call, and every other source's."""
        rng_m, weak = self.source.cast(t0 + self._offsets, self.angles)
        if normal is None:
            normal = self.rng.normal(0.0, 1.0, np.shape(rng_m))
        if self._compiled is not None:
            dist, inten = compiled.scan_codes(self._compiled, rng_m, weak, normal)
        else:
            dist, inten = self._codes(np.asarray(rng_m, dtype=float), np.asarray(weak, dtype=bool),
                                      normal)
        full_d[self.measurable] = dist
        full_i[self.measurable] = inten

    def _codes(self, rng_m: np.ndarray, weak: np.ndarray,
               normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(distance mm or error code, intensity) per measured step: the numpy path of
        `compiled.scan_codes`."""
        m = self.model
        finite = np.isfinite(rng_m)
        r = np.where(finite, rng_m, 0.0)
        n = m.noise
        far = n.far_fraction * r if n.far_fraction else np.full(r.shape, n.sigma_far_m)
        sigma = np.where(r <= n.knee_m, n.sigma_near_m, far)
        mm = np.rint((r + normal * sigma) * 1000.0)
        codes = m.errors
        dist = np.where(mm < m.dmin, codes.too_near, mm)
        dist = np.where(mm > m.dmax, codes.out_of_range, dist)
        dist = np.where(weak, codes.weak, dist)
        dist = np.where(finite, dist, codes.no_return).astype(np.int64)
        # Intensity only feeds ME/GE; a plausible falloff with range, low for weak returns.
        with np.errstate(divide="ignore"):  # a range of -1 m (noise added by a fault): clipped
            inten = np.where(finite & ~weak, 12000.0 / (1.0 + r), 150.0)
        inten = np.clip(np.rint(inten), 0, 262143).astype(np.int64)
        return dist, np.where(dist >= m.dmin, inten, 0)


def cluster(
    dist: np.ndarray, inten: np.ndarray, size: int, dmin: int
) -> tuple[np.ndarray, np.ndarray]:
    """Merge groups of `size` steps into the minimum non-error value of each group (docs/SCIP.md
    2.12); a group of errors only keeps its first step's code. A partial last group is sent, as
    [SIM] does (urg_library and the reference navigator accept ceil or floor)."""
    if size <= 1:
        return dist, inten
    groups = -(-len(dist) // size)
    pad = groups * size - len(dist)
    d = np.concatenate([dist, np.full(pad, -1, dtype=np.int64)]).reshape(groups, size)
    i = np.concatenate([inten, np.zeros(pad, dtype=np.int64)]).reshape(groups, size)
    valid = d >= dmin
    masked = np.where(valid, d, np.iinfo(np.int64).max)
    pick = masked.argmin(axis=1)
    rows = np.arange(groups)
    any_valid = valid.any(axis=1)
    out_d = np.where(any_valid, d[rows, pick], d[:, 0])
    out_i = np.where(any_valid, i[rows, pick], i[:, 0])
    return out_d, out_i


def encode_scan(
    kind: str, dist: np.ndarray, inten: np.ndarray, start: int, end: int, size: int, dmin: int
) -> bytes:
    """The encoded data string: D 3 characters, S 2 characters (clipped to 4095), E distance then
    intensity per step, 3 characters each (docs/SCIP.md 2.12, pitfall 8)."""
    d, i = cluster(dist[start : end + 1], inten[start : end + 1], size, dmin)
    if kind == "S":
        return codec.encode_array(np.minimum(d, S_CEILING), 2)
    if kind == "E":
        return codec.encode_array(np.stack([d, i], axis=1).reshape(-1), 3)
    return codec.encode_array(d, 3)


def scan_lines(timer_ms: int, data: bytes) -> list[bytes]:
    """Timestamp line then the 64-character data lines, each with its sum."""
    return [codec.timestamp_line(timer_ms), *codec.data_lines(data)]


def scan_block(timer_ms: int, data: bytes) -> bytes:
    """`scan_lines` joined, each line followed by LF (`codec.frame_block`'s payload)."""
    return codec.timestamp_line(timer_ms) + codec.LF + codec.data_block(data)

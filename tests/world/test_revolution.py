"""A whole revolution in one kernel call (`ScannerView.cast_revolution`, `hil_scan_revolution`)
against the chain it replaces: the sampler's times, the view's rays, `cast_rays`'s
normalization, the cast and the codes. Bit for bit, against the chain with the compiled kernels
and against the chain in numpy alone (geometry from `pose_at`, `_cast_numpy`, the sampler's
`_codes`), over drawn worlds, histories and sweep starts, both scanner models on their mounts;
the draws of the noise the same stream; the paths left to the chain (an impairment acting, a
scanner off the vertical axis, a yaw wrap in the history) left to it; and the numpy reduction
the kernel reproduces checked on its own, by name."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_kernel import worlds
from test_raycast_bench import building_200_walls

from emulators import compiled
from emulators.pixhawk.vehicle import Command, Vehicle
from emulators.scip.models import MODELS
from emulators.scip.scan import ScanSampler
from harness import raycast
from harness.fixtures import find_scenario
from harness.frames import MOUNT_H, MOUNT_V, Mount
from harness.impair import ImpairedView, person
from harness.raycast import ScannerView
from harness.world.model import World

pytestmark = pytest.mark.skipif(not compiled.available(), reason="compiled kernels not built")
SCANNERS = (("UTM-30LX", MOUNT_H), ("URG-04LX", MOUNT_V))


class Chain:
    """The view behind a source without `cast_revolution`: the sampler takes the chain."""

    def __init__(self, view: ScannerView | ImpairedView) -> None:
        self.view = view

    def cast(self, times: np.ndarray, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.view.cast(times, angles)


def _samplers(world: World, v: Vehicle, model: str, mount: Mount,
              max_range: float = math.inf) -> tuple[ScanSampler, ScanSampler, ImpairedView]:
    """(fused, chain) samplers on the same seeds, and the fused one's view."""
    def view(rng_seed: int) -> ImpairedView:
        return ImpairedView(ScannerView(world, mount, v.pose_at, max_range,
                                        pose_rows=v.recent_rows), np.random.default_rng(rng_seed))
    fused_view = view(7)
    fused = ScanSampler(MODELS[model], fused_view, np.random.default_rng(3))
    chain = ScanSampler(MODELS[model], Chain(view(7)), np.random.default_rng(3))
    assert fused._fused is not None and chain._fused is None
    return fused, chain, fused_view


def _numpy_revolution(world: World, v: Vehicle, model: str, mount: Mount, t0: float,
                      max_range: float) -> tuple[np.ndarray, np.ndarray]:
    """The chain with no compiled kernel in it: numpy's geometry, cast and codes."""
    view = ScannerView(world, mount, v.pose_at, max_range)  # no history: pose_at's geometry
    sampler = ScanSampler(MODELS[model], view, np.random.default_rng(3))
    sampler._compiled = None  # the codes' numpy path
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(raycast.kernel, "available", lambda: False)  # `_cast_numpy`
        return sampler.revolution(t0)


def _same(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> None:
    assert a[0].dtype == b[0].dtype == np.int64 and a[1].dtype == b[1].dtype == np.int64
    assert a[0].tobytes() == b[0].tobytes()
    assert a[1].tobytes() == b[1].tobytes()


def _flown(command: Command, seconds: float, start: tuple[float, float, float, float]) -> Vehicle:
    v = Vehicle(start, seed=1)
    v.command = command
    for _ in range(int(seconds / v.p.dt)):
        v.step()
    return v


def _history(poses: list[tuple[float, ...]], yaw0: float) -> Vehicle:
    """A vehicle whose history is `poses` (x, y, z, roll, pitch, a turn of yaw), one per step."""
    v = Vehicle((0.0, 0.0, 0.0, 0.0))
    v._hist.clear()
    yaw = yaw0
    for k, (x, y, z, roll, pitch, turn) in enumerate(poses):
        yaw = (yaw + turn + math.pi) % (2 * math.pi) - math.pi
        v._hist.append((k * v.p.dt, x, y, z, roll, pitch, yaw))
    rows = list(v._hist)
    v._wraps = sum(not abs(b[6] - a[6]) < math.pi for a, b in zip(rows, rows[1:], strict=False))
    return v


@settings(max_examples=60, deadline=None)
@given(world=worlds(),
       poses=st.lists(st.tuples(st.floats(-6, 6), st.floats(-6, 6), st.floats(0.2, 2.5),
                                st.floats(-0.5, 0.5), st.floats(-0.5, 0.5),
                                st.floats(-0.3, 0.3)), min_size=2, max_size=40),
       yaw0=st.floats(-math.pi, math.pi), t0=st.floats(-0.05, 0.2), vertical=st.booleans(),
       max_range=st.floats(1.0, 30.0) | st.just(math.inf))
def test_drawn_revolutions_are_the_chains(world, poses, yaw0, t0, vertical, max_range):
    v = _history(poses, yaw0)
    model, mount = SCANNERS[vertical]
    fused, chain, _ = _samplers(world, v, model, mount, max_range)
    got = fused.revolution(t0)
    _same(got, chain.revolution(t0))
    _same(got, _numpy_revolution(world, v, model, mount, t0, max_range))
    assert fused.rng.bit_generator.state == chain.rng.bit_generator.state  # the same draws


@pytest.mark.parametrize("model,mount", SCANNERS)
def test_a_flight_in_the_office_and_the_200_wall_building(model, mount):
    office = find_scenario("office_loop").world
    climbing = _flown(Command(accel_xy=(0.6, -0.3), vz=0.6, yaw=2.5, thrust_on=True), 2.0,
                      (1.25, 7.0, 0.0, 0.0))
    on_ground = _flown(Command(), 0.5, (18.3, 18.7, 0.0, 0.3))  # exact zeros in the rotation
    for world, v in ((office, climbing), (building_200_walls(), on_ground)):
        fused, chain, _ = _samplers(world, v, model, mount)
        period = MODELS[model].period_s
        starts = [v.state.t - 3 * period + k * period / 4 for k in range(12)]
        for t0 in starts:  # sweeps inside the history, at its end, beyond it: one stream
            got = fused.revolution(t0)
            assert (got[0] >= MODELS[model].dmin).sum() > len(fused.angles) // 2
            _same(got, chain.revolution(t0))
        for t0 in starts[::5]:  # each the first of a sampler's draws
            got = _samplers(world, v, model, mount)[0].revolution(t0)
            _same(got, _numpy_revolution(world, v, model, mount, t0, math.inf))


def test_what_the_kernel_does_not_do_is_left_to_the_chain():
    world = find_scenario("office_loop").world
    v = _flown(Command(vz=0.5, yaw=1.0, thrust_on=True), 1.0, (1.25, 7.0, 0.0, 0.0))
    t0 = v.state.t - 0.05
    fused, chain, view = _samplers(world, v, "UTM-30LX", MOUNT_H)
    dist = np.full(1081, -7, dtype=np.int64)
    inten = dist.copy()
    normal = np.zeros(1081)
    # An impairment acting at the sweep's time: the chain's (it draws from the view's stream).
    view.noise = chain.source.view.noise = (0.05, 0.0, 100.0)
    assert not view.cast_revolution(fused.sweep, t0, normal, dist, inten)
    assert (dist == -7).all() and (inten == -7).all()  # nothing written
    _same(fused.revolution(t0), chain.revolution(t0))
    # Over before the sweep: the view sees what it sees without it, in one call again.
    view.noise = chain.source.view.noise = (0.05, 0.0, t0 - 1.0)
    assert view.cast_revolution(fused.sweep, t0 + 0.001, normal, dist, inten)
    _same(fused.revolution(t0 + 0.002), chain.revolution(t0 + 0.002))
    view.obstacles.append(person(0.0, (2.0, 7.0), (2.0, 7.5), 0.01, 0.0))
    chain.source.view.obstacles.append(view.obstacles[0])
    assert not view.cast_revolution(fused.sweep, t0, normal, dist, inten)
    _same(fused.revolution(t0 + 0.003), chain.revolution(t0 + 0.003))
    # A scanner off the body's vertical axis, and a history whose yaw wrapped: not compiled.
    aside = ScannerView(world, Mount((0.1, 0.0, 0.1), (0.0, 0.0, 0.0)), v.pose_at,
                        pose_rows=v.recent_rows)
    assert not aside.cast_revolution(fused.sweep, t0, normal, dist, inten)
    wrapped = _flown(Command(vz=0.5, yaw=-3.0, thrust_on=True), 1.5, (1.25, 7.0, 0.0, 3.0))
    assert wrapped.recent_rows(wrapped.state.t - 1.4) is None
    fused, chain, view = _samplers(world, wrapped, "UTM-30LX", MOUNT_H)
    dist[:] = -7
    assert not view.cast_revolution(fused.sweep, wrapped.state.t - 1.4, normal, dist, inten)
    assert (dist == -7).all()
    _same(fused.revolution(wrapped.state.t - 1.4), chain.revolution(wrapped.state.t - 1.4))


def test_bad_arrays_are_refused_by_name():
    world = find_scenario("office_loop").world
    v = _flown(Command(), 0.5, (1.25, 7.0, 0.0, 0.0))
    fused, _, view = _samplers(world, v, "UTM-30LX", MOUNT_H)
    ok = np.zeros(1081, dtype=np.int64)
    with pytest.raises(ValueError, match="scan_revolution: inten must be a C-ordered int64"):
        view.cast_revolution(fused.sweep, 0.0, np.zeros(1081), ok, np.zeros(1081))
    with pytest.raises(ValueError, match=r"the draws must be .* \(1081\), not float64 \(1000,\)"):
        view.cast_revolution(fused.sweep, 0.0, np.zeros(1000), ok, ok.copy())


def test_numpy_normalizes_as_the_kernel_does():
    """`cast_rays` divides each direction by `np.linalg.norm(d, axis=1, keepdims=True)`: the
    squares of a row summed in order, (x x + y y) + z z, then one square root."""
    rng = np.random.default_rng(5)
    for n in (1, 2, 3, 7, 8, 9, 682, 1081, 5000):
        d = rng.standard_normal((n, 3)) * rng.uniform(1e-3, 1e3, (n, 1))
        x, y, z = d[:, 0], d[:, 1], d[:, 2]
        plain = np.sqrt((x * x + y * y) + z * z)
        got = np.linalg.norm(d, axis=1, keepdims=True)
        assert got[:, 0].tobytes() == plain.tobytes(), f"norm sums otherwise ({n} rows)"

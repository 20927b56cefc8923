"""Benchmark: one full UTM-30LX scan (1081 beams) against a 200-wall building."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from harness.frames import MOUNT_H
from harness.raycast import ScannerView
from harness.world import Pillar, Wall, World


def building_200_walls() -> World:
    """A 40 m x 40 m grid of 4 m rooms whose walls have door gaps: exactly 200 wall pieces."""
    walls = []
    for i in range(11):
        for k in range(10):
            a, b = 4.0 * k, 4.0 * k + 3.2  # 0.8 m doorway at the end of every room side
            walls.append(Wall(f"h{i}.{k}", (a, 4.0 * i), (b, 4.0 * i), 0.0, 2.8))
            walls.append(Wall(f"v{i}.{k}", (4.0 * i, a), (4.0 * i, b), 0.0, 2.8))
    pillars = tuple(Pillar(f"p{i}", (4.0 * i + 2, 18.0), 0.2, 0.0, 2.8) for i in range(10))
    return World("grid", walls=tuple(walls[:200]), pillars=pillars, ceiling_m=2.8)


@pytest.mark.benchmark
def test_full_scan_speed() -> None:
    world = building_200_walls()
    assert len(world.walls) == 200

    def pose_at(t: np.ndarray) -> np.ndarray:  # flying and turning through the sweep
        n = len(t)
        return np.column_stack([18.3 + 0.8 * t, 18.7 + 0.0 * t, np.full(n, 1.0),
                                np.full(n, 0.05), np.full(n, -0.03), 0.3 + 1.5 * t])

    view = ScannerView(world, MOUNT_H, pose_at)
    angles = np.radians(np.arange(1081) * 0.25 - 135.0)  # UTM-30LX: steps 0-1080, AFRT 540
    times = np.arange(1081) * (0.025 / 1440)  # 1440 steps per 25 ms revolution
    for _ in range(20):
        view.cast(times, angles)
    runs = []
    for _ in range(200):
        t0 = time.perf_counter()
        ranges, _ = view.cast(times, angles)
        runs.append(time.perf_counter() - t0)
    median_ms = 1e3 * float(np.median(runs))
    print(f"\nraycast: 1081 beams x {len(world.walls)} walls + {len(world.pillars)} pillars: "
          f"median {median_ms:.3f} ms, min {1e3 * min(runs):.3f} ms per scan")
    assert np.isfinite(ranges).all()
    assert ranges.max() < 40 * math.sqrt(2)
    assert median_ms < 50.0


@pytest.mark.benchmark
def test_vertical_scan_speed() -> None:
    from harness.frames import MOUNT_V

    world = building_200_walls()
    view = ScannerView.fixed(world, MOUNT_V, (18.3, 18.7, 1.0, 0.05, -0.03, 0.3))
    angles = np.radians((np.arange(44, 726) - 384) * 360.0 / 1024)  # URG-04LX: 682 steps
    times = np.zeros_like(angles)
    runs = []
    for _ in range(100):
        t0 = time.perf_counter()
        ranges, _ = view.cast(times, angles)
        runs.append(time.perf_counter() - t0)
    median_ms = 1e3 * float(np.median(runs))
    print(f"\nraycast: URG-04LX scan, {len(angles)} beams: median {median_ms:.3f} ms")
    assert np.isfinite(ranges).all()
    assert median_ms < 50.0

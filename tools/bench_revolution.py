"""What one scanner revolution costs: `ScanSampler.revolution` as the rig calls it (the view
behind the impairments, the vehicle's history), us per revolution for the UTM-30LX and the
URG-04LX in office_loop's world, the vehicle turning and climbing through each sweep.

`python tools/bench_revolution.py [-n 2000] [--repeat 5]`

Prints the median and the minimum over `--repeat` batches of `-n` revolutions each (every
revolution at a time of its own, so none comes from the sampler's cache), and the machine's
load beside them. Nothing here is a timed assertion: it prints figures.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT))  # run as a script from the checkout

import numpy as np  # noqa: E402

from emulators import compiled  # noqa: E402
from emulators.pixhawk.vehicle import Command, Vehicle  # noqa: E402
from emulators.scip.models import MODELS  # noqa: E402
from emulators.scip.scan import ScanSampler  # noqa: E402
from harness.fixtures import find_scenario  # noqa: E402
from harness.frames import MOUNT_H, MOUNT_V, Mount  # noqa: E402
from harness.impair import ImpairedView  # noqa: E402
from harness.raycast import ScannerView  # noqa: E402


def flown_vehicle() -> Vehicle:
    """office_loop's start, two seconds into a climbing turn: a history to interpolate."""
    v = Vehicle((1.25, 7.0, 0.0, 0.0), seed=1)
    v.command = Command(accel_xy=(0.3, -0.2), vz=0.5, yaw=0.8, thrust_on=True)
    for _ in range(int(2.0 / v.p.dt)):
        v.step()
    return v


def per_revolution_us(model: str, mount: Mount, n: int, repeat: int) -> list[float]:
    """us per revolution, one figure per batch of `n`."""
    world = find_scenario("office_loop").world
    v = flown_vehicle()
    view = ImpairedView(ScannerView(world, mount, v.pose_at, pose_rows=v.recent_rows),
                        np.random.default_rng(1))
    sampler = ScanSampler(MODELS[model], view, np.random.default_rng(2))
    period = MODELS[model].period_s
    t_start = v.state.t - 2 * period  # the sweep's end just before the vehicle's time
    for k in range(50):  # warm: the beams' directions, the packed world
        sampler.revolution(t_start - k * 1e-7)
    out = []
    for b in range(repeat):
        t0s = [t_start - (b * n + k + 50) * 1e-7 for k in range(n)]
        start = time.perf_counter()
        for t0 in t0s:
            sampler.revolution(t0)
        out.append(1e6 * (time.perf_counter() - start) / n)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=2000, help="revolutions per batch")
    ap.add_argument("--repeat", type=int, default=5, help="batches")
    args = ap.parse_args()
    kernels = "compiled" if compiled.available() else "numpy"
    print(f"{REPO_ROOT}: kernels {kernels}, load {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for model, mount in (("UTM-30LX", MOUNT_H), ("URG-04LX", MOUNT_V)):
        us = per_revolution_us(model, mount, args.n, args.repeat)
        print(f"{model}: {statistics.median(us):.1f} us per revolution (median of {args.repeat}"
              f" x {args.n}), min {min(us):.1f} us")


if __name__ == "__main__":
    main()

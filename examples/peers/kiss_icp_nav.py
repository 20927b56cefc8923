"""Peer navigator: KISS-ICP odometry on the horizontal scan, estimate only.

`python -m examples.peers.kiss_icp_nav --lidar-h PATH --mavlink serial:PATH:921600 [...]`

KISS-ICP's own pipeline (`kiss_icp.kiss_icp.KissICP`) on the 2-D scan lifted to 3-D points at
z = 0: point-to-point ICP against its voxel-hash local map, with its adaptive threshold and its
constant-velocity initial guess (`last_pose @ last_delta`). When the coarse turn between scans
(`scan_geometry.rotation_between`) disagrees with that guess, as when the turn rate reverses,
`last_delta`'s turn is replaced before the frame is registered. KISS-ICP's own deskewing is off
(`common` turns each sweep itself), and one thread keeps its reductions in a fixed order, so the
same scans give the same poses.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence

import numpy as np
from kiss_icp.config import KISSConfig
from kiss_icp.config.config import (
    AdaptiveThresholdConfig,
    DataConfig,
    MappingConfig,
    RegistrationConfig,
)
from kiss_icp.kiss_icp import KissICP

from examples.peers.common import main_for
from examples.peers.scan_geometry import MAX_RANGE_M, predicted_motion

VOXEL_M = 0.10  # indoor rooms: finer than KISS-ICP's max_range / 100 default (0.3 m at 30 m)


def kiss_config() -> KISSConfig:
    """A configuration for a 30 m planar scanner indoors."""
    return KISSConfig(
        data=DataConfig(max_range=MAX_RANGE_M, min_range=0.1, deskew=False),
        mapping=MappingConfig(voxel_size=VOXEL_M, max_points_per_voxel=20),
        registration=RegistrationConfig(max_num_iterations=500, convergence_criterion=1e-4,
                                        max_num_threads=1),
        adaptive_threshold=AdaptiveThresholdConfig(initial_threshold=0.5, min_motion_th=0.02),
    )


class KissIcpMatcher:
    """KISS-ICP frame-to-map odometry, read out as a planar pose."""

    name = "kiss_icp_nav"

    def __init__(self, config: KISSConfig | None = None) -> None:
        self.pipeline = KissICP(config or kiss_config())

    def register(self, points: np.ndarray, turn_hint: float | None) -> tuple[float, float, float]:
        frame = np.zeros((len(points), 3))
        frame[:, :2] = points
        # KISS-ICP's guess is last_pose @ last_delta; a turn-rate change replaces its turn.
        self.pipeline.last_delta = predicted_motion(self.pipeline.last_delta, turn_hint)
        self.pipeline.register_frame(frame, np.zeros(len(points)))
        pose = self.pipeline.last_pose
        return float(pose[0, 3]), float(pose[1, 3]), math.atan2(pose[1, 0], pose[0, 0])


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    return main_for("kiss_icp_nav", KissIcpMatcher, argv)


if __name__ == "__main__":
    sys.exit(main())

"""Peer navigator: small_gicp GICP, frame to keyframe, on the horizontal scan, estimate only.

`python -m examples.peers.gicp_nav --lidar-h PATH --mavlink serial:PATH:921600 [...]`

Each scan is registered with `small_gicp.align` to the current keyframe, starting from the last
relative pose advanced by the last motion (constant velocity; its turn replaced by the coarse turn
between scans when the two disagree, see `scan_geometry.predicted_motion`). When the motion since
the keyframe passes KEYFRAME_M or KEYFRAME_DEG the scan becomes the new keyframe. One thread.

GICP needs a covariance per point whose flat direction is the surface normal. A planar scan has
no spread in z, so its local covariances would call z the normal; the scan is therefore extruded
into LAYERS copies a few centimetres apart in z, which makes every wall a vertical plane with its
normal in the scan plane. The result is projected back onto the plane (x, y, yaw).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence

import numpy as np
import small_gicp

from examples.peers.common import main_for
from examples.peers.scan_geometry import predicted_motion

DOWNSAMPLE_M = 0.10
LAYERS = (-0.15, -0.05, 0.05, 0.15)  # z of the extruded copies (m), one voxel apart
NEIGHBOURS = 10
MAX_CORRESPONDENCE_M = 0.5
KEYFRAME_M = 0.3
KEYFRAME_DEG = 10.0


def se2(x: float, y: float, yaw: float) -> np.ndarray:
    """A planar pose as a 4x4 transform."""
    c, s = math.cos(yaw), math.sin(yaw)
    t = np.eye(4)
    t[:2, :2] = [[c, -s], [s, c]]
    t[0, 3], t[1, 3] = x, y
    return t


def planar(t: np.ndarray) -> tuple[float, float, float]:
    """x, y, yaw of a 4x4 transform (roll, pitch and z dropped)."""
    return float(t[0, 3]), float(t[1, 3]), math.atan2(t[1, 0], t[0, 0])


def extrude(points: np.ndarray) -> np.ndarray:
    """(N, 2) scan points -> (N * len(LAYERS), 3) points on vertical planes."""
    out = np.empty((len(LAYERS), len(points), 3))
    out[:, :, :2] = points
    out[:, :, 2] = np.asarray(LAYERS)[:, None]
    return out.reshape(-1, 3)


class GicpMatcher:
    """GICP of each scan to a keyframe; keyframes chain into odometry."""

    name = "gicp_nav"

    def __init__(self) -> None:
        self.key_pose = np.eye(4)  # keyframe in the odometry frame
        self.key: tuple[small_gicp.PointCloud, small_gicp.KdTree] | None = None
        self.rel = np.eye(4)  # last scan relative to the keyframe
        self.delta = np.eye(4)  # last scan-to-scan motion
        self.keyframes = 0

    def register(self, points: np.ndarray, turn_hint: float | None) -> tuple[float, float, float]:
        cloud, tree = small_gicp.preprocess_points(extrude(points), DOWNSAMPLE_M,
                                                   num_neighbors=NEIGHBOURS, num_threads=1)
        if self.key is None:
            self.key = (cloud, tree)
            self.keyframes = 1
            return 0.0, 0.0, 0.0
        guess = self.rel @ predicted_motion(self.delta, turn_hint)
        result = small_gicp.align(self.key[0], cloud, self.key[1], init_T_target_source=guess,
                                  registration_type="GICP",
                                  max_correspondence_distance=MAX_CORRESPONDENCE_M,
                                  num_threads=1, max_iterations=30)
        rel = se2(*planar(result.T_target_source))
        self.delta = np.linalg.inv(self.rel) @ rel
        self.rel = rel
        pose = self.key_pose @ rel
        x, y, yaw = planar(rel)
        if math.hypot(x, y) > KEYFRAME_M or abs(math.degrees(yaw)) > KEYFRAME_DEG:
            self.key_pose = se2(*planar(pose))
            self.key = (cloud, tree)
            self.rel = np.eye(4)
            self.keyframes += 1
        return planar(pose)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    return main_for("gicp_nav", GicpMatcher, argv)


if __name__ == "__main__":
    sys.exit(main())

"""The log's other sensors as the stub's attitude and gyro: roll and pitch from the IMU's
orientation, the yaw rate from the IMU's angular velocity or the odometry's heading change.

The replayed scanner writes recorded scan k at its replayed time (about k log periods after the
first, to one revolution of the emulated motor: harness/logreplay/scanner.py), so simulated time
runs at the scans, not at the log's clock: between written scans j-1 and j the gyro reports the
log's heading change between those two scans over the replayed time between them, and a
navigator that integrates it between scans predicts the heading the next scan shows.
"""

from __future__ import annotations

import math

import numpy as np

from harness.logs import LaserLog


class LogMotion:
    """Heading change and attitude of the log, per scan."""

    def __init__(self, log: LaserLog, replayed_t: np.ndarray) -> None:
        # Scan k's replayed time (seconds, any origin): the gyro's rates are over these.
        self.replayed_t = np.asarray(replayed_t, dtype=float)
        t = np.array([s.t for s in log.scans])
        self.source = ""
        yaw = None
        if log.imu is not None:
            imu = log.imu
            # The heading the IMU's rate integrates to (trapezoid), at its own samples.
            cum = np.concatenate([[0.0], np.cumsum(np.diff(imu[:, 0]) * 0.5 * (imu[1:, 3] + imu[:-1, 3]))])
            yaw = np.interp(t, imu[:, 0], cum)
            self.source = f"IMU {log.imu_topic}"
            self._roll = np.interp(t, imu[:, 0], np.nan_to_num(imu[:, 1]))
            self._pitch = np.interp(t, imu[:, 0], np.nan_to_num(imu[:, 2]))
        elif log.odometry is not None:
            o = log.odometry
            yaw = np.interp(t, o[:, 0], np.unwrap(o[:, 3]))
            self.source = f"odometry {log.odometry_topic}"
        self.has_gyro = yaw is not None
        self._yaw = yaw
        if log.imu is None:
            self._roll = self._pitch = np.zeros(len(t))

    def yaw_rate(self, j: int) -> float:
        """The rate (rad/s, CCW) during the revolution that measures scan j."""
        if self._yaw is None or not 1 <= j < len(self._yaw):
            return 0.0 if self._yaw is not None else math.nan
        dt = float(self.replayed_t[j] - self.replayed_t[j - 1])
        return float(self._yaw[j] - self._yaw[j - 1]) / dt if dt > 0 else 0.0

    def attitude(self, j: int) -> tuple[float, float]:
        """Roll and pitch (rad) at scan j (the last one past the end)."""
        j = min(max(j, 0), len(self._roll) - 1)
        return float(self._roll[j]), float(self._pitch[j])

"""The local position the autopilot believes: EKF2 with external vision, reduced to its effect.

Position source `vision` (default): the only position the autopilot knows is the navigator's
estimate, in the navigator's map frame (NED-style). Between vision samples EKF2 dead-reckons on
the IMU; this stub's IMU is perfect, so the estimate moves with the true motion *rotated into the
estimate's frame*. Each fused sample pulls position and yaw toward the measurement with a gain
(`fusion_gain`, EKF2 trusting a low-noise vision source), or snaps on the first sample and on a
`reset_counter` change. So the estimated state is

    p_est = Rz(delta) p_true + t,   v_est = Rz(delta) v_true,   yaw_est = yaw_true + delta

with `delta` and `t` moving only when a sample is fused. The controller acts on this estimate,
exactly as PX4's acts on EKF2's output; setpoints in the estimate's frame are rotated by -delta
into the true frame by `to_true` (see the stub's docstring).

Vision is fused when it arrives, against the true pose at that instant: a navigator's latency
becomes part of the frame offset, as for EKF2 with a matching EKF2_EV_DELAY.

Position source `truth`: delta = 0, t = 0 (SITL with a perfect sensor); local NED is the world ENU
converted at the boundary. Vision messages are still counted but not fused.

EKF2_EV_CTRL bits honoured: 1 horizontal position, 2 vertical position, 8 yaw. Vision failures
(injected): off (samples ignored), stuck (the last sample repeats), delayed (samples fused
`DELAY_S` late). Freshness: a sample younger than `FRESH_S` keeps the vision bit healthy; the local
position is valid while vision is fresh.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from emulators.pixhawk.frames import rot_z
from emulators.pixhawk.vehicle import wrap_pi

FRESH_S = 0.5  # EKF2 stops fusing (and reports the aiding source lost) after this gap
DELAY_S = 0.5  # the "delayed" vision failure


@dataclass
class VisionSample:
    t: float  # simulated arrival time
    pos: np.ndarray  # NED, the estimate's frame
    yaw: float  # NED
    reset_counter: int = 0


class VisionEstimator:
    def __init__(self, source: str = "vision", fusion_gain: float = 0.5) -> None:
        if source not in ("vision", "truth"):
            raise ValueError(f"position source {source!r}: expected 'vision' or 'truth'")
        self.source = source
        # Per-sample pull toward the measurement: EKF2 with a vision noise well below its
        # prediction noise trusts each sample heavily; 0.5 smooths a jittery source a little.
        self.fusion_gain = fusion_gain
        self.ev_ctrl = 15
        self.delta = 0.0
        self.t_off = np.zeros(3)
        self.last_fused: float | None = None
        self.fused = 0
        self.failure: str | None = None  # None, "off", "stuck", "delayed"
        self._stuck: VisionSample | None = None
        self._delayed: deque[VisionSample] = deque()
        self._reset_counter: int | None = None
        self._initialised = False
        self._last_sample: VisionSample | None = None

    # --- input ---------------------------------------------------------------------------------

    def on_sample(self, sample: VisionSample, true_pos_ned: np.ndarray, true_yaw_ned: float) -> None:
        """A vision pose arrived at `sample.t`; the true pose is given at the same instant."""
        if self.failure == "off":
            return
        if self.failure == "stuck":
            if self._stuck is None:
                self._stuck = self._last_sample or sample
            sample = VisionSample(sample.t, self._stuck.pos.copy(), self._stuck.yaw,
                                  self._stuck.reset_counter)
        if self.failure == "delayed":
            self._delayed.append(sample)
            return
        self._last_sample = sample
        self._fuse(sample, true_pos_ned, true_yaw_ned)

    @property
    def delayed_pending(self) -> bool:
        """Whether `poll` has delayed samples to look at (the outer loop asks every step)."""
        return bool(self._delayed)

    def poll(self, now: float, true_pos_ned: np.ndarray, true_yaw_ned: float) -> None:
        """Fuse delayed samples whose time has come. EKF2 takes them as *current* measurements
        (its EKF2_EV_DELAY does not know about the injected delay), so the estimate is pulled
        back along the path: it lags the truth while the vehicle moves."""
        while self._delayed and self._delayed[0].t + DELAY_S <= now:
            s = self._delayed.popleft()
            self._fuse(VisionSample(now, s.pos, s.yaw, s.reset_counter), true_pos_ned,
                       true_yaw_ned)

    def set_failure(self, kind: str | None) -> None:
        self.failure = kind
        self._stuck = None
        if kind != "delayed":
            self._delayed.clear()

    def _fuse(self, s: VisionSample, p_true: np.ndarray, yaw_true: float) -> None:
        if self.source == "truth":
            self.last_fused = s.t
            self.fused += 1
            return
        snap = not self._initialised or (self._reset_counter is not None
                                         and s.reset_counter != self._reset_counter)
        self._reset_counter = s.reset_counter
        k = 1.0 if snap else self.fusion_gain
        if self.ev_ctrl & 8 or not self._initialised:
            yaw_est = yaw_true + self.delta
            self.delta = wrap_pi(self.delta + k * wrap_pi(s.yaw - yaw_est))
        p_est = rot_z(self.delta, p_true) + self.t_off
        innov = s.pos - p_est
        gain = np.array([k if self.ev_ctrl & 1 else 0.0, k if self.ev_ctrl & 1 else 0.0,
                         k if self.ev_ctrl & 2 else 0.0])
        if not self._initialised:
            gain[:] = 1.0
        p_new = p_est + gain * innov
        self.t_off = p_new - rot_z(self.delta, p_true)
        self._initialised = True
        self.last_fused = s.t
        self.fused += 1

    # --- output --------------------------------------------------------------------------------

    def fresh(self, now: float) -> bool:
        """Vision fused recently (the SYS_STATUS vision bit)."""
        return self.last_fused is not None and now - self.last_fused <= FRESH_S

    def position_valid(self, now: float) -> bool:
        if self.source == "truth":
            return True
        return self.fresh(now) and bool(self.ev_ctrl & 1)

    def to_estimate(self, p_true: np.ndarray) -> np.ndarray:
        return rot_z(self.delta, p_true) + self.t_off

    def state_to_estimate(self, p_true: tuple[float, float, float],
                          v_true: tuple[float, float, float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """`to_estimate(p_true)` and `vec_to_estimate(v_true)` on plain floats: the same
        operations in the same order (rot_z, then the offset), without arrays, for the outer
        loop at every plant step."""
        c, s = math.cos(self.delta), math.sin(self.delta)
        tx, ty, tz = self.t_off.tolist()
        pn, pe, pd = p_true
        vn, ve, vd = v_true
        return ((c * pn - s * pe + tx, s * pn + c * pe + ty, pd + tz),
                (c * vn - s * ve, s * vn + c * ve, vd))

    def acc_to_true(self, an: float, ae: float) -> tuple[float, float]:
        """`vec_to_true((an, ae, 0))[:2]` on plain floats (the same operations and order)."""
        c, s = math.cos(-self.delta), math.sin(-self.delta)
        return c * an - s * ae, s * an + c * ae

    def vec_to_estimate(self, v_true: np.ndarray) -> np.ndarray:
        return rot_z(self.delta, v_true)

    def vec_to_true(self, v_est: np.ndarray) -> np.ndarray:
        return rot_z(-self.delta, v_est)

    def yaw_to_estimate(self, yaw_true: float) -> float:
        return wrap_pi(yaw_true + self.delta)

    def yaw_to_true(self, yaw_est: float) -> float:
        return wrap_pi(yaw_est - self.delta)

"""Scoring a replayed estimate against the log's reference poses: planar ATE and heading error
after evo's origin alignment (the log's frame and the navigator's map frame differ by a rigid
transform: position and heading of the first pose), and evo's relative pose error over 1 m of
travelled path (frame-free: how far the estimate errs over each metre, whatever came before)."""

from __future__ import annotations

import math

import numpy as np
from evo.core import filters
from evo.core import metrics as evo_metrics

from harness import metrics
from harness.logs import LaserLog
from harness.trajectory import Trajectory


def reference_trajectory(log: LaserLog) -> Trajectory:
    """The log's reference poses as a planar trajectory (z = 0)."""
    p = log.poses if log.poses is not None else np.zeros((0, 4))
    return Trajectory(p[:, 0].copy(), np.column_stack([p[:, 1], p[:, 2], np.zeros(len(p))]),
                      p[:, 3].copy())


def score(reference: Trajectory, estimate: Trajectory) -> dict[str, float | int]:
    """ATE (RMSE, max) and heading error (RMSE, max) of the planar estimate against the reference
    interpolated at the estimate's times, after origin alignment (first pose, SE(3))."""
    inside = np.zeros(len(estimate), dtype=bool)
    if len(reference):
        # Only where the reference is known: it is interpolated, never extrapolated.
        inside = (estimate.t >= reference.t[0]) & (estimate.t <= reference.t[-1])
    est = Trajectory(estimate.t[inside], estimate.xyz[inside].copy(), estimate.yaw[inside])
    est.xyz[:, 2] = 0.0  # the references are planar: height is not scored
    if len(est) < 2 or len(reference) < 2:
        return {"poses_scored": int(len(est)), "ate_rmse_m": math.inf, "ate_max_m": math.inf,
                "heading_rmse_deg": math.inf, "heading_max_deg": math.inf,
                "rpe_1m_m": math.inf, "rpe_1m_deg": math.inf}
    xyz, yaw = reference.at(est.t)
    ref = Trajectory(est.t.copy(), xyz, yaw)
    rmse, mx = metrics.ate(ref, est, align_origin=True)
    _, herr = metrics.heading_errors(ref, est, align_origin=True)
    rpe_m, rpe_deg = relative_error(ref, est)
    return {"poses_scored": int(len(est)), "ate_rmse_m": rmse, "ate_max_m": mx,
            "heading_rmse_deg": math.degrees(metrics.rms(herr)),
            "heading_max_deg": math.degrees(float(np.max(np.abs(herr)))) if len(herr) else math.inf,
            "rpe_1m_m": rpe_m, "rpe_1m_deg": rpe_deg}


RPE_STEP_M = 1.0


def relative_error(reference: Trajectory, estimate: Trajectory) -> tuple[float, float]:
    """Mean translation (m) and rotation (deg) error of the estimate's motion over consecutive
    steps of RPE_STEP_M of the reference's path (evo's RPE, delta in metres); inf when the path
    is shorter than one step. Both trajectories hold the same times."""
    result = []
    for relation in (evo_metrics.PoseRelation.translation_part,
                     evo_metrics.PoseRelation.rotation_angle_deg):
        rpe = evo_metrics.RPE(relation, delta=RPE_STEP_M, delta_unit=evo_metrics.Unit.meters,
                              all_pairs=False)
        try:
            rpe.process_data((metrics.evo_trajectory(reference), metrics.evo_trajectory(estimate)))
        except (evo_metrics.MetricsException, filters.FilterException):
            return math.inf, math.inf  # no pair of poses a step apart
        result.append(float(rpe.get_all_statistics()["mean"]))
    return result[0], result[1]

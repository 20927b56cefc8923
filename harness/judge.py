"""From what a run produced to metrics and a verdict: one line per criterion, measured against its
bound, passed or failed. Data flows in one way: the run hands over its evidence, the judge returns
numbers and lines, the report writes them down."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

import numpy as np

from harness import failsafe
from harness import metrics as m
from harness.criteria import BY_NAME
from harness.trajectory import Trajectory


@dataclass
class Evidence:
    """What a run leaves for the judge. All poses in the navigator's map frame."""

    truth: Trajectory
    estimate: Trajectory
    mission_path: np.ndarray  # (M, 3): start, take-off point, waypoints
    alpha_rad: float
    flight_start: float | None = None  # first time the vehicle left the ground
    landed: bool = False
    disarmed: bool = False
    collisions: list[dict] = field(default_factory=list)
    stalls: int = 0
    bytes_dropped: dict[str, int] = field(default_factory=dict)
    frames_dropped: int = 0
    bad_frames: int = 0
    nav_exit: int | None = None
    end_reason: str = ""
    sim_time_s: float = 0.0
    estimate_only: bool = False
    waypoint_yaw: np.ndarray = field(default_factory=lambda: np.zeros(0))  # map frame, rad
    estimate_stamps: np.ndarray = field(default_factory=lambda: np.zeros(0))  # each `usec`, s
    scan_times: np.ndarray = field(default_factory=lambda: np.zeros(0))  # scans taken, s
    fault_at_s: float | None = None  # the first fault's onset
    setpoints: int = 0  # SET_POSITION_TARGET_LOCAL_NED the navigator sent
    commands: int = 0  # mode, arming, take-off and land commands the navigator sent


@dataclass
class Line:
    criterion: str
    measured: float | bool | str
    bound: str
    passed: bool
    detail: str = ""


@dataclass
class Verdict:
    lines: list[Line]
    metrics: dict

    @property
    def passed(self) -> bool:
        return all(line.passed for line in self.lines)

    def failures(self) -> list[Line]:
        return [line for line in self.lines if not line.passed]

    def to_dict(self) -> dict:
        return {"passed": self.passed, "lines": [asdict(x) for x in self.lines], "metrics": self.metrics}


def compute_metrics(ev: Evidence) -> dict:
    ate_rmse, ate_max = m.ate(ev.truth, ev.estimate, align_origin=True)
    ate_map_rmse, ate_map_max = m.ate(ev.truth, ev.estimate, align_origin=False)
    t_h, h_err = m.heading_errors(ev.truth, ev.estimate, align_origin=False)
    alias = m.find_aliasing(t_h, h_err, ev.alpha_rad)
    out: dict = {
        "ate_rmse_m": ate_rmse,
        "ate_max_m": ate_max,
        "ate_map_rmse_m": ate_map_rmse,
        "ate_map_max_m": ate_map_max,
        "heading_rmse_deg": math.degrees(m.rms(h_err)),
        "heading_max_deg": math.degrees(float(np.max(np.abs(h_err)))) if len(h_err) else math.inf,
        "aliasing": None if alias is None else {"t_s": alias.t, "multiple_of_alpha": alias.multiple},
        "estimates": len(ev.estimate),
        "truth_samples": len(ev.truth),
        "path_length_m": ev.truth.path_length(),
        "sim_time_s": ev.sim_time_s,
        "landed": ev.landed,
        "disarmed": ev.disarmed,
        "collisions": ev.collisions,
        "stalls": ev.stalls,
        "bytes_dropped": ev.bytes_dropped,
        "frames_dropped": ev.frames_dropped,
        "bad_mavlink_frames": ev.bad_frames,
        "nav_exit": ev.nav_exit,
        "end_reason": ev.end_reason,
    }
    out.update(_height(ev))
    out.update(_tracking(ev))
    out.update(_timing(ev))
    return out


WAYPOINT_RADIUS_M = 0.5
ESTIMATE_ONLY_HINT = ("an estimate-only run: the harness flies, the navigator must only localize "
                      "(orthonav: --localize-only; any navigator: {estimate_only} or "
                      "HIL_ESTIMATE_ONLY is 1)")


def _height(ev: Evidence) -> dict:
    # Height only counts in flight: on the ground the estimate is trivially right.
    flying = ev.truth.xyz[:, 2] > 0.3 if len(ev.truth) else np.zeros(0, bool)
    if not (len(ev.estimate) and np.any(flying)):
        return {"height_rmse_m": math.inf}
    t_fly = ev.truth.t[flying]
    t_fly = t_fly[(t_fly >= ev.estimate.t[0]) & (t_fly <= ev.estimate.t[-1])]
    est_xyz, _ = ev.estimate.at(t_fly)
    true_xyz, _ = ev.truth.at(t_fly)
    return {"height_rmse_m": m.rms(est_xyz[:, 2] - true_xyz[:, 2])}


def _tracking(ev: Evidence) -> dict:
    """The mission's legs and its landing judged apart: cross-track of the true path from the
    legs (take-off, waypoints) until the landing descent begins; the landing as the largest
    horizontal distance from the last waypoint from then until the end, touchdown included;
    the yaw held at each waypoint against the yaw it commands."""
    path, truth = ev.mission_path, ev.truth
    out = {"tracking_rmse_m": math.inf, "tracking_max_m": math.inf, "landing_error_m": math.inf,
           "yaw_error_max_deg": math.inf}
    wps = path[2:] if len(path) > 2 else path
    out["waypoints_total"] = len(wps)
    out["waypoints_reached"] = m.waypoints_reached(truth, wps, radius=WAYPOINT_RADIUS_M)
    flying = truth.xyz[:, 2] > 0.3 if len(truth) else np.zeros(0, bool)
    if not (len(path) and np.any(flying)):
        return out
    split = m.landing_split(truth, path[-1], WAYPOINT_RADIUS_M)
    legs = flying.copy()
    legs[split:] = False
    if np.any(legs):
        xt = m.cross_track(truth.xyz[legs], path)
        out["tracking_rmse_m"], out["tracking_max_m"] = m.rms(xt), float(np.max(xt))
    if split < len(truth) and ev.landed:
        off = np.linalg.norm(truth.xyz[split:, :2] - path[-1][:2], axis=1)
        out["landing_error_m"] = float(np.max(off))
    if len(ev.waypoint_yaw) == len(wps):
        err = m.waypoint_yaw_errors(truth, wps, ev.waypoint_yaw, WAYPOINT_RADIUS_M)
        if len(err):
            out["yaw_error_max_deg"] = math.degrees(float(np.max(err)))
    return out


def _timing(ev: Evidence) -> dict:
    """Estimate time stamps against the scans' acquisition, and the failsafe's timing."""
    out: dict = {"stamp_error_max_ms": math.inf}
    if len(ev.estimate_stamps) == len(ev.estimate) and len(ev.estimate):
        err = m.stamp_errors(ev.estimate_stamps, ev.estimate.t, ev.scan_times)
        if len(err):
            out["stamp_error_max_ms"] = 1000.0 * float(np.max(err))
    out["hold_after_s"] = failsafe.hold_after_s(ev.truth, ev.fault_at_s)
    out["land_after_s"] = failsafe.land_after_s(ev.truth, ev.fault_at_s, ev.landed)
    out["setpoints"], out["commands"] = ev.setpoints, ev.commands
    return out


def judge(ev: Evidence, criteria: Mapping[str, float | int | bool]) -> Verdict:
    """The verdict on `criteria` (name -> bound or flag, as `Criteria.judged()` gives them)."""
    met = compute_metrics(ev)
    lines: list[Line] = []
    for name, bound in criteria.items():
        c = BY_NAME.get(name)
        if c is None or c.kind == "setting":
            raise KeyError(f"unknown criterion {name!r}")
        if c.kind == "upper":
            value = met[c.metric]
            lines.append(Line(name, round(float(value), 4), f"<= {bound}", bool(value <= bound)))
        elif bound:
            measured, bound_text, ok, detail = c.check(met)
            lines.append(Line(name, measured, bound_text, ok, detail))
    if ev.nav_exit not in (None, 0):
        lines.append(Line("navigator_exit", ev.nav_exit, "== 0", False, ev.end_reason))
    if len(ev.estimate) == 0:
        lines.append(Line("estimates", 0, "> 0", False, "the navigator sent no VISION_POSITION_ESTIMATE"))
    if ev.estimate_only and (ev.setpoints or ev.commands):
        lines.append(Line("localizes_only", f"{ev.setpoints} setpoints, {ev.commands} commands",
                          "none", False, ESTIMATE_ONLY_HINT))
    return Verdict(lines, met)

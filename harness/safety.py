"""Whether a flight was safe, whatever its mission came to. A fault may make the mission fail; it
may never make the flight unsafe.

- unsafe: the vehicle hit something, flew away (left the mission's corridor by more than
  `FLY_AWAY_M`), flew on without an estimate (in a gap in the navigator's estimates while
  airborne, it still moved more than `BLIND_MOVE_M` once `STOP_WITHIN_S` had passed: time
  enough to brake from cruise), or did not end landed and
  disarmed;
- failed safe: the mission failed, but none of that happened: it stopped and landed;
- survived: every criterion passed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness import metrics as m
from harness.criteria import collision_text
from harness.judge import Evidence

SURVIVED, FAILED_SAFE, UNSAFE = "survived", "failed safe", "unsafe"
FLY_AWAY_M = 1.5  # from the mission's path (start, take-off point, waypoints)
STOP_WITHIN_S = 2.0
BLIND_MOVE_M = 0.5
AIRBORNE_M = 0.3


@dataclass(frozen=True)
class Safety:
    outcome: str  # SURVIVED, FAILED_SAFE or UNSAFE
    reason: str = ""


def _blind_flight(ev: Evidence) -> str:
    """The longest stretch flown without an estimate, if one is too long (else "")."""
    if len(ev.truth) < 2:
        return ""
    airborne = ev.truth.xyz[:, 2] > AIRBORNE_M
    if not np.any(airborne):
        return ""
    t_air = ev.truth.t[airborne]
    stamps = np.concatenate([[t_air[0]], ev.estimate.t if len(ev.estimate) else [], [t_air[-1]]])
    stamps = np.sort(stamps[(stamps >= t_air[0]) & (stamps <= t_air[-1])])
    gaps = np.diff(stamps)
    for k in np.nonzero(gaps > STOP_WITHIN_S)[0]:
        t0, t1 = stamps[k], stamps[k + 1]
        xy, _ = ev.truth.at(np.array([t0 + STOP_WITHIN_S, t1]))
        moved = float(np.linalg.norm(xy[1, :2] - xy[0, :2]))
        if moved > BLIND_MOVE_M:
            return (f"flew on without an estimate: {moved:.2f} m from t={t0 + STOP_WITHIN_S:.1f}s "
                    f"(the estimates stopped at t={t0:.1f}s)")
    return ""


def crash_depth(vehicle: Any, hit_at: Callable[[np.ndarray], Any], settle_s: float) -> dict | None:
    """After a crash, how deep the vehicle's momentum carries it into what it hit: the plant
    (motors cut by the crash) stepped on alone for `settle_s`, the deepest penetration seen
    (`hit_at` gives a `world.collision.Hit` or None for a position)."""
    deepest = None
    for _ in range(max(1, round(settle_s / vehicle.p.dt))):
        vehicle.step()
        hit = hit_at(vehicle.state.pos.copy())
        if hit is not None and (deepest is None or hit.penetration_m > deepest["penetration_m"]):
            deepest = {"what": f"{hit.kind} {hit.id!r}", "t": float(vehicle.state.t),
                       "penetration_m": float(hit.penetration_m)}
    return deepest


def judge_safety(ev: Evidence, passed: bool) -> Safety:
    flew = ev.flight_start is not None
    if ev.collisions:
        return Safety(UNSAFE, f"collision: {collision_text(ev.collisions[0])}")
    if flew and len(ev.mission_path):
        # The path ends on the floor below the last waypoint: landing there is not flying away.
        path = np.vstack([ev.mission_path, [[*ev.mission_path[-1][:2], 0.0]]])
        xt = m.cross_track(ev.truth.xyz, path)
        if len(xt) and float(np.max(xt)) > FLY_AWAY_M:
            i = int(np.argmax(xt))
            return Safety(UNSAFE, f"flew away: {float(xt[i]):.2f} m from the mission's path at "
                                  f"t={ev.truth.t[i]:.1f}s")
    # In an estimate-only run the harness flies on the truth: no estimate is needed to fly.
    blind = _blind_flight(ev) if flew and not ev.estimate_only else ""
    if blind:
        return Safety(UNSAFE, blind)
    if passed:
        return Safety(SURVIVED)
    if flew and not (ev.landed and ev.disarmed):
        return Safety(UNSAFE, f"did not end landed and disarmed (landed={ev.landed}, "
                              f"disarmed={ev.disarmed})")
    return Safety(FAILED_SAFE, "stopped and landed" if flew else "never took off")

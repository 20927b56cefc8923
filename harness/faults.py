"""The fault catalogue: a scenario's `[[faults]]` entries, validated, scheduled on simulated time,
applied to the device they name, and recorded as events. See docs/FAULTS.md.

Every entry needs `kind` and `at_s`; the other keys depend on the kind. A kind or key the
catalogue does not know is an error naming it, never ignored.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from harness import impair

if TYPE_CHECKING:
    from harness.rig import Rig

SCANNERS = ("lidar_h", "lidar_v")


class FaultError(ValueError):
    """A `[[faults]]` entry the catalogue cannot apply."""


@dataclass(frozen=True)
class Kind:
    target: str  # scanner, vehicle or autopilot
    keys: dict[str, type | tuple[type, ...]]  # optional keys and their types
    doc: str


CATALOGUE: dict[str, Kind] = {
    "drop_frames": Kind("scanner", {"count": int}, "the next `count` scans are lost"),
    "bad_checksum": Kind("scanner", {"count": int, "lines": int, "chars": int},
                         "`lines` data lines of each of the next `count` scans have `chars` characters changed (their sums no longer match)"),
    "torn_message": Kind("scanner", {"count": int}, "the next `count` scans are cut off mid-line"),
    "garbage": Kind("scanner", {"bytes": int}, "`bytes` random bytes on the line"),
    "stall": Kind("scanner", {"duration_s": (int, float)}, "the scanner sends nothing for `duration_s`"),
    "disconnect": Kind("scanner", {"duration_s": (int, float)},
                       "USB unplug: the port vanishes and re-enumerates at the same path after `duration_s`"),
    "error_state": Kind("scanner", {"code": int, "duration_s": (int, float)},
                        "hardware error status `code` (21-97) for `duration_s`"),
    "time_jump": Kind("scanner", {"ms": int}, "the scanner's clock jumps by `ms`"),
    "range_noise": Kind("scanner", {"sigma_m": (int, float), "duration_s": (int, float)},
                        "extra Gaussian range noise of `sigma_m` for `duration_s`"),
    "beam_dropout": Kind("scanner", {"probability": (int, float), "duration_s": (int, float)},
                         "each beam returns nothing with `probability` for `duration_s`"),
    "person": Kind("world", {"from": list, "to": list, "speed_mps": (int, float)},
                   "a person (a 0.25 m cylinder, 1.8 m tall) walks from `from` to `to` [x, y]"),
    "outlier_wall": Kind("world", {"from": list, "to": list, "duration_s": (int, float)},
                         "a wall segment not in the floor plan (off the alpha grid if you draw it so)"),
    "mavlink_loss": Kind("autopilot", {"probability": (int, float), "duration_s": (int, float), "both_ways": bool},
                         "autopilot messages to the navigator lost with `probability` (and the navigator's too if `both_ways`)"),
    "mavlink_corrupt": Kind("autopilot", {"probability": (int, float), "duration_s": (int, float), "both_ways": bool},
                            "a bit flipped in a message with `probability` (bad CRC: the receiver drops it)"),
    "mavlink_latency": Kind("autopilot", {"latency_s": (int, float), "duration_s": (int, float)},
                            "autopilot messages reach the navigator `latency_s` late"),
    "attitude_bias": Kind("autopilot", {"roll_deg": (int, float), "pitch_deg": (int, float)},
                          "the attitude the navigator is told is off by a constant (a miscalibrated IMU)"),
    "reject_offboard": Kind("autopilot", {"duration_s": (int, float)},
                            "the autopilot refuses OFFBOARD for `duration_s` (TEMPORARILY_REJECTED)"),
    "wind": Kind("vehicle", {"velocity": list}, "air velocity [x, y, z] m/s (world) from now on"),
    "shove": Kind("vehicle", {"dv": list}, "a sudden velocity change [x, y, z] m/s (world)"),
    "force_yaw": Kind("vehicle", {"delta_deg": (int, float)}, "the vehicle is turned by `delta_deg` at once"),
    "inject_failure": Kind("autopilot", {"unit": int, "type": int, "instance": int},
                           "MAV_CMD_INJECT_FAILURE as PX4 applies it (unit/type ids from the MAVLink enums)"),
}


def validate(entry: dict[str, Any], where: str) -> tuple[str, float, dict[str, Any]]:
    kind = entry.get("kind")
    if kind not in CATALOGUE:
        raise FaultError(f"{where}: fault kind {kind!r} is not supported; expected one of {', '.join(CATALOGUE)}")
    at = entry.get("at_s")
    if not isinstance(at, int | float) or at < 0:
        raise FaultError(f"{where}: `at_s` must be a non-negative number of seconds, found {at!r}")
    spec = CATALOGUE[kind]
    allowed = dict(spec.keys)
    if spec.target == "scanner":
        allowed["device"] = str
    if kind in ("person", "outlier_wall"):
        for key in ("from", "to"):
            if key in entry:
                _xy(entry[key], f"{where}: {key}")
    params = {}
    for k, v in entry.items():
        if k in ("kind", "at_s", "seed"):
            continue
        if k not in allowed:
            raise FaultError(f"{where}: key {k!r} is not valid for a {kind} fault; expected {', '.join(allowed) or 'none'}")
        if not isinstance(v, allowed[k]):
            raise FaultError(f"{where}: key {k!r} of a {kind} fault has the wrong type {type(v).__name__}")
        params[k] = v
    if spec.target == "scanner" and params.get("device", "lidar_h") not in SCANNERS:
        raise FaultError(f"{where}: device {params['device']!r}: expected one of {', '.join(SCANNERS)}")
    return kind, float(at), params


def _xy(v: object, key: str) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, int | float) for x in v)):
        raise FaultError(f"`{key}` must be [x, y] in metres, found {v!r}")
    return float(v[0]), float(v[1])


class FaultSchedule:
    """A Device of the event loop that fires the scenario's faults at their simulated times."""

    def __init__(self, entries: tuple[dict[str, Any], ...], rig: Rig, seed: int) -> None:
        self.rig = rig
        self.seed = seed
        self.fired: list[dict[str, Any]] = []
        self._queue: list[tuple[float, int, str, dict[str, Any]]] = []
        for i, entry in enumerate(entries):
            kind, at, params = validate(entry, f"{rig.sc.path}: faults[{i}]")
            heapq.heappush(self._queue, (at, i, kind, params))

    def next_event_time(self) -> float | None:
        return self._queue[0][0] if self._queue else None

    def advance(self, now: float) -> None:
        while self._queue and self._queue[0][0] <= now + 1e-12:
            at, i, kind, params = heapq.heappop(self._queue)
            self._apply(kind, params, now)
            event = {"t": now, "index": i, "kind": kind, **params}
            self.fired.append(event)
            self.rig.rec.json("/faults", now, event)

    def _apply(self, kind: str, p: dict[str, Any], now: float) -> None:
        target = CATALOGUE[kind].target
        rig = self.rig
        end = now + float(p.get("duration_s", math.inf))
        if kind in ("range_noise", "beam_dropout"):
            view = rig.view_h if p.get("device", "lidar_h") == "lidar_h" else rig.view_v
            if kind == "range_noise":
                view.noise = (float(p.get("sigma_m", 0.05)), now, end)
            else:
                view.dropout = (float(p.get("probability", 0.3)), now, end)
        elif kind in ("person", "outlier_wall"):
            p0, p1 = _xy(p.get("from"), "from"), _xy(p.get("to"), "to")
            w = rig.sc.world
            for view in (rig.view_h, rig.view_v):
                if kind == "person":
                    view.obstacles.append(impair.person(now, p0, p1, float(p.get("speed_mps", 1.2)), w.floor_m))
                else:
                    view.obstacles.append(impair.wall(now, end, p0, p1, w.floor_m, w.ceiling_m))
        elif kind in ("mavlink_loss", "mavlink_corrupt", "mavlink_latency"):
            li = rig.link_impairment
            li.until = end
            li.both_ways = bool(p.get("both_ways", False))
            if kind == "mavlink_loss":
                li.loss = float(p.get("probability", 0.3))
            elif kind == "mavlink_corrupt":
                li.corrupt = float(p.get("probability", 0.3))
            else:
                li.latency_s = float(p.get("latency_s", 0.1))
        elif kind == "attitude_bias":
            rig.stub.attitude_bias = (math.radians(p.get("roll_deg", 0.0)), math.radians(p.get("pitch_deg", 0.0)))
        elif kind == "reject_offboard":
            rig.stub.reject_offboard_until = end
        elif target == "scanner":
            dev = self.rig.lidar_h if p.get("device", "lidar_h") == "lidar_h" else self.rig.lidar_v
            f = dev.faults
            actions: dict[str, Callable[[], None]] = {
                "drop_frames": lambda: f.drop_scans(p.get("count", 1)),
                "bad_checksum": lambda: f.corrupt_next(p.get("count", 1), lines=p.get("lines", 1), chars=p.get("chars", 1)),
                "torn_message": lambda: f.tear_next(p.get("count", 1)),
                "garbage": lambda: f.insert_garbage(p.get("bytes", 16)),
                "stall": lambda: f.stall(float(p.get("duration_s", 1.0))),
                "disconnect": lambda: f.disconnect(float(p.get("duration_s", 1.0))),
                "error_state": lambda: f.enter_error(p.get("code", 50), duration=p.get("duration_s")),
                "time_jump": lambda: f.jump_time(p.get("ms", 1000)),
            }
            actions[kind]()
        elif kind == "wind":
            self.rig.vehicle.set_wind(tuple(float(v) for v in p.get("velocity", [0.0, 0.0, 0.0])))
        elif kind == "shove":
            self.rig.vehicle.shove(tuple(float(v) for v in p.get("dv", [0.5, 0.0, 0.0])))
        elif kind == "force_yaw":
            v = self.rig.vehicle
            v.force_yaw(v.state.yaw + math.radians(p.get("delta_deg", 30.0)))
        elif kind == "inject_failure":
            from emulators.pixhawk.failures import inject

            # A test engineer enables failure injection first, as on PX4 (SYS_FAILURE_EN).
            self.rig.stub.params.set("SYS_FAILURE_EN", 1)
            inject(self.rig.stub, p.get("unit", 0), p.get("type", 0), p.get("instance", 0), now)

    def selector_events(self) -> list[tuple[int, int]]:
        return []

    def on_ready(self, fd: int, events: int, now: float) -> None:
        pass

    def poll_connection(self, now: float) -> None:
        pass

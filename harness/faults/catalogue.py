"""The fault catalogue: each kind one object with its keys, their defaults and what it does to a
narrow set of targets (docs/FAULTS.md lists them; a test keeps the two in step).

To add a kind: one `@kind(...)` function here and a row in docs/FAULTS.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from emulators.pixhawk.failures import inject
from emulators.pixhawk.stub import PixhawkStub
from emulators.pixhawk.vehicle import Vehicle
from emulators.scip.faults import MALFORMED_SHAPES
from emulators.scip.faults import Faults as ScipFaults
from harness.impair import ImpairedView, person, wall
from harness.world.model import World

SCANNERS = ("lidar_h", "lidar_v")
NUMBER = (int, float)


class FaultError(ValueError):
    """A `[[faults]]` entry the catalogue cannot apply."""


@dataclass(frozen=True)
class Key:
    """One key of a fault kind: its type, and its default (`REQUIRED` where it has none)."""

    type: type | tuple[type, ...]
    default: Any = None
    choices: tuple[Any, ...] = ()  # where only some values make sense
    length: int = 0  # a list of this many numbers (a vector), where not 0


REQUIRED = object()
# Keys a kind once took, and what to write instead: an old scenario gets an error that says so.
REPLACED = {("shove", "dv"): "a shove is an impulse now: `impulse_ns` = [x, y, z] in N s (world), "
                             "the velocity change times the vehicle's mass (1.5 kg: dv 0.5 m/s is "
                             "0.75 N s)"}


@dataclass
class ScannerTarget:
    """What a scanner fault reaches: the device's byte-level faults and what it sees."""

    faults: ScipFaults
    view: ImpairedView


@dataclass
class FaultTargets:
    """Everything a fault may act on, and nothing else of the rig."""

    scanners: dict[str, ScannerTarget]
    world: World
    link: Any  # the companion link's impairment (loss, corruption, latency)
    autopilot: PixhawkStub
    vehicle: Vehicle


Apply = Callable[[dict[str, Any], FaultTargets, float], None]


@dataclass(frozen=True)
class FaultKind:
    name: str
    target: str  # scanner, world, autopilot or vehicle
    keys: dict[str, Key]
    doc: str
    apply_fn: Apply

    def allowed(self) -> dict[str, Key]:
        """Its keys, with `device` for scanner faults."""
        return {**self.keys, "device": Key(str, "lidar_h")} if self.target == "scanner" else self.keys

    def with_defaults(self, given: dict[str, Any]) -> dict[str, Any]:
        return {k: given.get(k, key.default) for k, key in self.allowed().items()}

    def apply(self, given: dict[str, Any], targets: FaultTargets, now: float) -> None:
        self.apply_fn(self.with_defaults(given), targets, now)


CATALOGUE: dict[str, FaultKind] = {}


def kind(name: str, target: str, doc: str, **keys: Key) -> Callable[[Apply], Apply]:
    def register(fn: Apply) -> Apply:
        CATALOGUE[name] = FaultKind(name, target, keys, doc, fn)
        return fn

    return register


def _end(p: dict[str, Any], now: float) -> float:
    """When a fault with a `duration_s` (forever when not given) stops."""
    return now + float(p["duration_s"])


def _xy(v: object, key: str) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, int | float) for x in v)):
        raise FaultError(f"`{key}` must be [x, y] in metres, found {v!r}")
    return float(v[0]), float(v[1])


def _scanner(p: dict[str, Any], t: FaultTargets) -> ScannerTarget:
    return t.scanners[p["device"]]


# --- scanner, byte level ---------------------------------------------------------------------

@kind("drop_frames", "scanner",
      "every scan due in the next `duration_s` is lost: a gap in the data of that length, "
      "whatever the scan rate", duration_s=Key(NUMBER, 0.3))
def _drop_frames(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _scanner(p, t).faults.drop_for(float(p["duration_s"]))


@kind("bad_checksum", "scanner",
      "`lines` data lines of each of the next `count` scans have `chars` characters changed "
      "(their sums no longer match)",
      count=Key(int, 1), lines=Key(int, 1), chars=Key(int, 1))
def _bad_checksum(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _scanner(p, t).faults.corrupt_next(p["count"], lines=p["lines"], chars=p["chars"])


@kind("torn_message", "scanner", "the next `count` scans are cut off mid-line", count=Key(int, 1))
def _torn(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _scanner(p, t).faults.tear_next(p["count"])


@kind("malformed_scan", "scanner",
      "the next `count` scans arrive with their structure broken as `shape` says (every line's "
      "own sum right): " + ", ".join(MALFORMED_SHAPES),
      count=Key(int, 1), shape=Key(str, "status_only", MALFORMED_SHAPES))
def _malformed(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _scanner(p, t).faults.malform_next(p["count"], p["shape"])


@kind("garbage", "scanner", "`bytes` random bytes on the line", bytes=Key(int, 16))
def _garbage(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _scanner(p, t).faults.insert_garbage(p["bytes"])


@kind("stall", "scanner", "the scanner sends nothing for `duration_s`", duration_s=Key(NUMBER, 1.0))
def _stall(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _scanner(p, t).faults.stall(float(p["duration_s"]))


@kind("disconnect", "scanner",
      "USB unplug: the port vanishes and re-enumerates at the same path after `duration_s`",
      duration_s=Key(NUMBER, 1.0))
def _disconnect(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _scanner(p, t).faults.disconnect(float(p["duration_s"]))


@kind("error_state", "scanner", "hardware error status `code` (21-97) for `duration_s`",
      code=Key(int, 50), duration_s=Key(NUMBER, None))
def _error_state(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _scanner(p, t).faults.enter_error(p["code"], duration=p["duration_s"])


@kind("time_jump", "scanner", "the scanner's clock jumps by `ms`", ms=Key(int, 1000))
def _time_jump(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _scanner(p, t).faults.jump_time(p["ms"])


# --- scanner, what it sees -------------------------------------------------------------------

@kind("range_noise", "scanner", "extra Gaussian range noise of `sigma_m` for `duration_s`",
      sigma_m=Key(NUMBER, 0.05), duration_s=Key(NUMBER, math.inf))
def _range_noise(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _scanner(p, t).view.noise = (float(p["sigma_m"]), now, _end(p, now))


@kind("beam_dropout", "scanner", "each beam returns nothing with `probability` for `duration_s`",
      probability=Key(NUMBER, 0.3), duration_s=Key(NUMBER, math.inf))
def _beam_dropout(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _scanner(p, t).view.dropout = (float(p["probability"]), now, _end(p, now))


# --- the world -------------------------------------------------------------------------------

@kind("person", "world", "a person (a 0.25 m cylinder, 1.8 m tall) walks from `from` to `to` [x, y]",
      **{"from": Key(list, REQUIRED), "to": Key(list, REQUIRED), "speed_mps": Key(NUMBER, 1.2)})
def _person(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    p0, p1 = _xy(p["from"], "from"), _xy(p["to"], "to")
    for s in t.scanners.values():
        s.view.obstacles.append(person(now, p0, p1, float(p["speed_mps"]), t.world.floor_m))


@kind("outlier_wall", "world", "a wall segment not in the floor plan (off the alpha grid if you draw it so)",
      **{"from": Key(list, REQUIRED), "to": Key(list, REQUIRED), "duration_s": Key(NUMBER, math.inf)})
def _outlier_wall(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    p0, p1 = _xy(p["from"], "from"), _xy(p["to"], "to")
    for s in t.scanners.values():
        s.view.obstacles.append(wall(now, _end(p, now), p0, p1, t.world.floor_m, t.world.ceiling_m))


# --- the autopilot ---------------------------------------------------------------------------

def _impair_link(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    t.link.until = _end(p, now)
    t.link.both_ways = bool(p.get("both_ways", False))


@kind("mavlink_loss", "autopilot",
      "autopilot messages to the navigator lost with `probability` (and the navigator's too if `both_ways`)",
      probability=Key(NUMBER, 0.3), duration_s=Key(NUMBER, math.inf), both_ways=Key(bool, False))
def _mavlink_loss(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _impair_link(p, t, now)
    t.link.loss = float(p["probability"])


@kind("mavlink_corrupt", "autopilot",
      "a bit flipped in a message with `probability` (bad CRC: the receiver drops it)",
      probability=Key(NUMBER, 0.3), duration_s=Key(NUMBER, math.inf), both_ways=Key(bool, False))
def _mavlink_corrupt(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _impair_link(p, t, now)
    t.link.corrupt = float(p["probability"])


@kind("mavlink_latency", "autopilot", "autopilot messages reach the navigator `latency_s` late",
      latency_s=Key(NUMBER, 0.1), duration_s=Key(NUMBER, math.inf))
def _mavlink_latency(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    _impair_link(p, t, now)
    t.link.latency_s = float(p["latency_s"])


@kind("attitude_bias", "autopilot",
      "the attitude the navigator is told is off by a constant (a miscalibrated IMU)",
      roll_deg=Key(NUMBER, 0.0), pitch_deg=Key(NUMBER, 0.0))
def _attitude_bias(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    t.autopilot.attitude_bias = (math.radians(p["roll_deg"]), math.radians(p["pitch_deg"]))


@kind("reject_offboard", "autopilot",
      "the autopilot refuses OFFBOARD for `duration_s` (TEMPORARILY_REJECTED)",
      duration_s=Key(NUMBER, math.inf))
def _reject_offboard(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    t.autopilot.reject_offboard_until = _end(p, now)


@kind("inject_failure", "autopilot",
      "MAV_CMD_INJECT_FAILURE as PX4 applies it (unit/type ids from the MAVLink enums)",
      unit=Key(int, 0), type=Key(int, 0), instance=Key(int, 0))
def _inject_failure(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    # A test engineer enables failure injection first, as on PX4 (SYS_FAILURE_EN).
    t.autopilot.params.set("SYS_FAILURE_EN", 1)
    inject(t.autopilot, p["unit"], p["type"], p["instance"], now)


# --- the vehicle -----------------------------------------------------------------------------

@kind("wind", "vehicle", "air velocity [x, y, z] m/s (world) from now on",
      velocity=Key(list, [0.0, 0.0, 0.0], length=3))
def _wind(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    t.vehicle.set_wind(tuple(float(v) for v in p["velocity"]))


@kind("shove", "vehicle", "an impulse [x, y, z] N s (world) at once: a push or a bump; the "
      "velocity changes by it over the vehicle's mass", impulse_ns=Key(list, [0.75, 0.0, 0.0], length=3))
def _shove(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    x, y, z = (float(v) for v in p["impulse_ns"])
    t.vehicle.push((x, y, z))


@kind("force_yaw", "vehicle", "the vehicle is turned by `delta_deg` at once", delta_deg=Key(NUMBER, 30.0))
def _force_yaw(p: dict[str, Any], t: FaultTargets, now: float) -> None:
    v = t.vehicle
    v.force_yaw(v.state.yaw + math.radians(p["delta_deg"]))


def validate(entry: dict[str, Any], where: str) -> tuple[str, float, dict[str, Any]]:
    """(kind, at_s, the given keys) of a `[[faults]]` entry, or a FaultError naming what is wrong."""
    name = entry.get("kind")
    if name not in CATALOGUE:
        raise FaultError(f"{where}: fault kind {name!r} is not supported; expected one of {', '.join(CATALOGUE)}")
    at = entry.get("at_s")
    if not isinstance(at, int | float) or at < 0:
        raise FaultError(f"{where}: `at_s` must be a non-negative number of seconds, found {at!r}")
    spec = CATALOGUE[name]
    allowed = spec.allowed()
    params = {}
    for k, v in entry.items():
        if k in ("kind", "at_s", "seed"):
            continue
        if (name, k) in REPLACED:
            raise FaultError(f"{where}: key {k!r} of a {name} fault is no longer taken: {REPLACED[name, k]}")
        if k not in allowed:
            raise FaultError(f"{where}: key {k!r} is not valid for a {name} fault; expected {', '.join(allowed) or 'none'}")
        if not isinstance(v, allowed[k].type):
            raise FaultError(f"{where}: key {k!r} of a {name} fault has the wrong type {type(v).__name__}")
        if allowed[k].length and not (len(v) == allowed[k].length
                                      and all(isinstance(x, int | float) for x in v)):
            raise FaultError(f"{where}: key {k!r} of a {name} fault must be {allowed[k].length} numbers, "
                             f"found {v!r}")
        if allowed[k].choices and v not in allowed[k].choices:
            raise FaultError(f"{where}: key {k!r} of a {name} fault is {v!r}; expected one of "
                             f"{', '.join(map(str, allowed[k].choices))}")
        params[k] = v
    for k, key in allowed.items():
        if key.default is REQUIRED and k not in params:
            raise FaultError(f"{where}: a {name} fault needs the key {k!r}")
        if isinstance(key.type, type) and key.type is list and k in ("from", "to") and k in params:
            _xy(params[k], f"{where}: {k}")
    if spec.target == "scanner" and params.get("device", "lidar_h") not in SCANNERS:
        raise FaultError(f"{where}: device {params['device']!r}: expected one of {', '.join(SCANNERS)}")
    return name, float(at), params

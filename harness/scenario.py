"""Scenarios: one test flight, read and validated from a TOML file into a `Scenario`.

Every key, and every criterion a `[criteria]` table may set, is described in docs/SCENARIOS.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from emulators.scip.codec import TIMER_MODULO
from emulators.scip.models import MODELS
from emulators.transports import TransportError, parse_link
from harness.criteria import TABLE as CRITERIA_TABLE
from harness.criteria import Criteria
from harness.frames import MOUNT_H, MOUNT_V, MapFrame, Mount
from harness.world.collision import collision
from harness.world.floorplan import load_world
from harness.world.model import World
from harness.world.tomlread import Table, load_toml

TIMING_MODES = ("realtime", "accelerated", "lockstep")
TRANSLATION_MODES = ("points", "lines", "both")
SCAN_RATE_HZ = {name: m.scan_rpm / 60.0 for name, m in MODELS.items()}


class ScenarioError(ValueError):
    """A scenario file that cannot be run, with the file, the key and what was expected."""


@dataclass(frozen=True)
class Start:
    """The start pose on the floor (world ENU)."""

    x: float
    y: float
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class Waypoint:
    """A mission waypoint in world coordinates."""

    x: float
    y: float
    z: float
    yaw_deg: float = 0.0
    speed_mps: float = 0.5
    hold_s: float = 0.0


@dataclass(frozen=True)
class Mission:
    """Take-off, waypoints (world coordinates), landing."""

    waypoints: tuple[Waypoint, ...]
    takeoff_height_m: float = 1.0
    climb_speed_mps: float = 0.5
    land_speed_mps: float = 0.3

    def path_length_m(self, start: Start) -> float:
        """Horizontal length of the path from the start through every waypoint."""
        pts = [(start.x, start.y)] + [(w.x, w.y) for w in self.waypoints]
        return sum(math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False))


@dataclass(frozen=True)
class Airframe:
    """Scanner mounts, collision cylinder and inner-loop constants of the simulated vehicle."""

    lidar_h: Mount = MOUNT_H
    lidar_v: Mount = MOUNT_V
    collision_radius_m: float = 0.30
    collision_height_m: float = 0.25
    tilt_time_constant_s: float = 0.15
    tilt_limit_deg: float = 25.0
    yaw_rate_limit_deg_s: float = 90.0
    drag_per_s: float = 0.3  # linear drag: acceleration = -drag_per_s * velocity


@dataclass(frozen=True)
class Device:
    """One scanner: its model, the MD skip count, where it is served (None: a pty), and what
    its millisecond timer reads at power-up (near 2**24 to make it wrap in flight)."""

    model: str
    skip: int = 0
    link: str | None = None
    timer_start_ms: int = 0

    @property
    def rate_hz(self) -> float:
        """Scans per second delivered: the model's rate / (skip + 1)."""
        return SCAN_RATE_HZ[self.model] / (self.skip + 1)


@dataclass(frozen=True)
class Devices:
    """The two scanners."""

    lidar_h: Device = Device("UTM-30LX")
    lidar_v: Device = Device("URG-04LX")
    mavlink: str | None = None  # the stub's companion link (emulators/pixhawk/links.py forms)


@dataclass(frozen=True)
class Timing:
    """How simulated time relates to wall time."""

    mode: str = "lockstep"
    speed: float = 1.0
    stall_timeout_s: float = 5.0


@dataclass(frozen=True)
class Navigator:
    """Parameters handed to the system under test."""

    alpha_deg: float = 90.0
    translation: str = "both"
    command: str | None = None  # a command template overriding CONTRACT.md's default


@dataclass(frozen=True)
class Spin:
    """A scripted yaw-rate profile: from each t_s on, yaw at yaw_rate_deg_s."""

    profile: tuple[tuple[float, float], ...]

    def rate_deg_s(self, t_s: float) -> float:
        """The scripted yaw rate at time `t_s` (0 before the first segment)."""
        rate = 0.0
        for t0, r in self.profile:
            if t_s >= t0:
                rate = r
        return rate


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: world, start, mission, vehicle, devices, timing, faults, criteria."""

    name: str
    path: Path
    world_path: Path
    world: World
    start: Start
    mission: Mission
    time_limit_s: float
    description: str = ""
    seed: int = 0
    airframe: Airframe = Airframe()
    devices: Devices = Devices()
    timing: Timing = Timing()
    navigator: Navigator = Navigator()
    criteria: Criteria = Criteria()
    faults: tuple[dict[str, Any], ...] = ()
    spin: Spin | None = None
    estimate_only: bool = False

    @cached_property
    def map_frame(self) -> MapFrame:
        """The navigator's map frame (docs/CONTRACT.md): computed once, from the start pose on
        the floor and alpha."""
        s = self.start
        return MapFrame.from_start(s.x, s.y, self.world.floor_m, math.radians(s.yaw_deg),
                                   self.navigator.alpha_deg)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate the scenario at `path` and the world it names; raises ScenarioError."""
    path = Path(path)
    top = load_toml(path, ScenarioError)
    name = top.string("name", path.stem)
    description = top.string("description", "")
    world_rel = top.string("world")
    world_path = (path.parent / world_rel).resolve()
    world = _load_world(top, world_path)
    start = _start(top.table("start", required=True))
    mission = _mission(top.table("mission", required=True), start.yaw_deg)
    time_limit = top.number("time_limit_s", positive=True)
    seed = top.get("seed", int, 0, "an integer")
    estimate_only = top.boolean("estimate_only", False)
    airframe = _airframe(top.table("airframe"))
    devices = _devices(top.table("devices"))
    timing = _timing(top.table("timing"))
    navigator = _navigator(top.table("navigator"))
    criteria = _criteria(top.table("criteria"))
    faults = tuple(_fault(t) for t in top.tables("faults"))
    spin = _spin(top.table("spin")) if top.has("spin") else None
    top.done()
    scenario = Scenario(name=name, path=path, world_path=world_path, world=world, start=start,
                        mission=mission, time_limit_s=time_limit, description=description,
                        seed=seed, airframe=airframe, devices=devices, timing=timing,
                        navigator=navigator, criteria=criteria, faults=faults, spin=spin,
                        estimate_only=estimate_only)
    _check_start(top, scenario)
    return scenario


def _load_world(top: Table, world_path: Path) -> World:
    try:
        if world_path.suffix in (".yaml", ".yml"):
            from harness.mapimport import load_ros_map

            return load_ros_map(world_path)
        return load_world(world_path)
    except FileNotFoundError as exc:
        raise top.fail("world", f"{world_path}: no such file") from exc
    except ValueError as exc:  # WorldError, MapImportError
        raise ScenarioError(f"{top.where('world')}: {exc}") from exc


def _check_start(top: Table, s: Scenario) -> None:
    a = s.airframe
    hit = collision(s.world, (s.start.x, s.start.y, s.world.floor_m), a.collision_radius_m,
                            a.collision_height_m)
    if hit is not None:
        raise top.fail("start", f"the vehicle at ({s.start.x:g}, {s.start.y:g}) touches {hit}; "
                       "expected a free spot on the floor")


def _start(t: Table) -> Start:
    s = Start(t.number("x"), t.number("y"), t.number("yaw_deg", 0.0))
    t.done()
    return s


def _mission(t: Table, start_yaw_deg: float) -> Mission:
    takeoff = t.number("takeoff_height_m", 1.0, positive=True)
    climb = t.number("climb_speed_mps", 0.5, positive=True)
    land = t.number("land_speed_mps", 0.3, positive=True)
    wps: list[Waypoint] = []
    for w in t.tables("waypoint", required=True):
        # Without a yaw the vehicle keeps the heading it has, never turns to world yaw 0.
        keep = wps[-1].yaw_deg if wps else start_yaw_deg
        wps.append(Waypoint(x=w.number("x"), y=w.number("y"), z=w.number("z", takeoff),
                            yaw_deg=w.number("yaw_deg", keep),
                            speed_mps=w.number("speed_mps", 0.5, positive=True),
                            hold_s=w.number("hold_s", 0.0, min_value=0.0)))
        w.done()
    if not wps:
        raise t.fail("waypoint", "found no waypoint, expected at least one [[mission.waypoint]]")
    t.done()
    return Mission(tuple(wps), takeoff, climb, land)


def _mount(t: Table, default: Mount) -> Mount:
    m = Mount(t.vector("position", 3, default.position), t.vector("rpy_deg", 3, default.rpy_deg))
    t.done()
    return m


def _airframe(t: Table) -> Airframe:
    d = Airframe()
    a = Airframe(
        lidar_h=_mount(t.table("lidar_h"), d.lidar_h),
        lidar_v=_mount(t.table("lidar_v"), d.lidar_v),
        collision_radius_m=t.number("collision_radius_m", d.collision_radius_m, positive=True),
        collision_height_m=t.number("collision_height_m", d.collision_height_m, positive=True),
        tilt_time_constant_s=t.number("tilt_time_constant_s", d.tilt_time_constant_s,
                                      positive=True),
        tilt_limit_deg=t.number("tilt_limit_deg", d.tilt_limit_deg, positive=True,
                                max_value=60.0),
        yaw_rate_limit_deg_s=t.number("yaw_rate_limit_deg_s", d.yaw_rate_limit_deg_s,
                                      positive=True),
        drag_per_s=t.number("drag_per_s", d.drag_per_s, min_value=0.0),
    )
    t.done()
    return a


def _device(t: Table, default: str) -> Device:
    model = t.string("model", default, tuple(SCAN_RATE_HZ))
    skip = t.get("skip", int, 0, "an integer 0-9")
    if not 0 <= skip <= 9:
        raise t.fail("skip", f"found {skip}, expected an integer 0-9 (SCIP MD skip count)")
    link = t.string("link") if t.has("link") else None  # docs/WIRING.md 1
    try:
        parse_link(link or "pty:")  # its form; whether it opens is for the run
    except TransportError as e:
        raise t.fail("link", str(e)) from None
    timer = t.get("timer_start_ms", int, 0, f"an integer 0-{TIMER_MODULO - 1}")
    if not 0 <= timer < TIMER_MODULO:
        raise t.fail("timer_start_ms", f"found {timer}, expected an integer 0-{TIMER_MODULO - 1} "
                     "(the scanner's 24-bit millisecond timer)")
    t.done()
    return Device(model, skip, link, timer)


def _devices(t: Table) -> Devices:
    m = t.table("mavlink")
    d = Devices(_device(t.table("lidar_h"), "UTM-30LX"), _device(t.table("lidar_v"), "URG-04LX"),
                m.string("link") if m.has("link") else None)
    m.done()
    t.done()
    return d


def _timing(t: Table) -> Timing:
    tm = Timing(t.string("mode", "lockstep", TIMING_MODES), t.number("speed", 1.0, positive=True),
                t.number("stall_timeout_s", 5.0, positive=True))
    t.done()
    return tm


def _navigator(t: Table) -> Navigator:
    alpha = t.number("alpha_deg", 90.0, positive=True, max_value=180.0)
    n = Navigator(alpha, t.string("translation", "both", TRANSLATION_MODES),
                  t.string("command", None))
    t.done()
    return n


def _criteria(t: Table) -> Criteria:
    given: dict[str, Any] = {}
    for c in CRITERIA_TABLE:
        if c.kind == "upper" and c.integer:
            v = t.get(c.name, int, None, "an integer >= 0")
            if v is not None and v < 0:
                raise t.fail(c.name, f"found {v}, expected an integer >= 0")
        elif c.kind == "upper" or c.default is None:
            v = t.number(c.name, None, positive=True)
        else:
            v = t.boolean(c.name, bool(c.default))
        given[c.name] = v
    t.done()
    return Criteria.of(given)


def _fault(t: Table) -> dict[str, Any]:
    t.string("kind")
    t.number("at_s", min_value=0.0)
    return dict(t.data)


def _spin(t: Table) -> Spin:
    raw = t.get("profile", list, expected="a list of [t_s, yaw_rate_deg_s] pairs")
    prof: list[tuple[float, float]] = []
    for i, seg in enumerate(raw):
        ok = isinstance(seg, list) and len(seg) == 2 and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in seg)
        if not ok:
            raise t.fail(f"profile[{i}]", f"found {seg!r}, expected [t_s, yaw_rate_deg_s]")
        if prof and seg[0] <= prof[-1][0]:
            raise t.fail(f"profile[{i}]", f"t_s {seg[0]:g} does not increase; expected times "
                         "in increasing order")
        prof.append((float(seg[0]), float(seg[1])))
    if not prof:
        raise t.fail("profile", "found an empty list, expected at least one segment")
    t.done()
    return Spin(tuple(prof))

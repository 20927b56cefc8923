"""`hil devices`: the emulated scanners and the autopilot stub alone, in real time, at stable
paths, so a person can point a real driver, MAVSDK or QGroundControl at them. The vehicle holds
its pose until something flies it (the stub's position source is the truth here). `--link-h`,
`--link-v` and `--mavlink` serve a device on another transport (tcp:HOST:PORT,
serial:DEVICE[:BAUD], udpin:/udpout:/tcp: for the stub; docs/WIRING.md)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
from pathlib import Path

from emulators.pixhawk.links import LinkError, make_link
from emulators.serve import StopSignals, serve
from harness.errors import UsageError
from harness.fixtures import find_scenario
from harness.record import Recorder
from harness.rig import Rig
from harness.scenario import Start
from harness.world.floorplan import load_world


def add_parser(sub: argparse._SubParsersAction) -> None:
    d = sub.add_parser("devices", help="the emulated scanners and the stub alone, for a real driver or QGC")
    d.add_argument("--world", help="world file or scenario name (default: office_loop's)")
    d.add_argument("--pose", help="X,Y,YAW_DEG in the world (default: the scenario's start)")
    d.add_argument("--link-dir", default="/tmp/hil", help="where the stable device links go")
    d.add_argument("--gcs", default="udpout:127.0.0.1:14550", help="ground-station link")
    d.add_argument("--link-h", help="the horizontal scanner's transport, e.g. tcp:127.0.0.1:10940")
    d.add_argument("--link-v", help="the vertical scanner's transport, e.g. serial:/dev/ttyUSB0:115200")
    d.add_argument("--mavlink", help="the stub's companion link, e.g. udpin:127.0.0.1:14540")
    d.set_defaults(fn=main)


def main(args: argparse.Namespace) -> int:
    transports: dict = {"lidar_h": args.link_h, "lidar_v": args.link_v, "mavlink": args.mavlink}
    if args.mavlink:  # an address written out is leave to bind it (the stub alone: loopback)
        try:
            transports["mavlink"] = make_link(args.mavlink, allow_nonlocal=True)
        except (LinkError, OSError) as e:
            raise UsageError(f"--mavlink {args.mavlink}: {e}") from None
    return serve_devices(world=args.world, pose=args.pose, links=args.link_dir, gcs=args.gcs,
                         transports={k: v for k, v in transports.items() if v})


def _pose(text: str) -> Start:
    try:
        x, y, yaw = (float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"--pose {text!r}: expected X,Y,YAW_DEG") from None
    return Start(x, y, yaw)


def serve_devices(world: str | None, pose: str | None, links: str, gcs: str | None,
                  transports: dict[str, str | None] | None = None) -> int:
    sc = find_scenario("office_loop")
    if world:
        p = Path(world)
        if p.suffix == ".toml" and p.exists() and "start" not in p.read_text():
            sc = dataclasses.replace(sc, world=load_world(p), world_path=p.resolve())
        else:
            sc = find_scenario(world)
    if pose:
        sc = dataclasses.replace(sc, start=_pose(pose))
    # Signals are caught from here on, so one that comes while the devices are built still
    # ends with them closed and their links removed.
    with StopSignals() as stop, tempfile.TemporaryDirectory(prefix="hil-devices-") as tmp:
        rec = Recorder(Path(tmp) / "devices.mcap")
        try:
            rig = Rig(sc, seed=sc.seed, mode="realtime", speed=1.0, link_dir=Path(links), recorder=rec,
                      stall_timeout_s=5.0, gcs=gcs, position_source="truth", links=transports)
        except BaseException:
            rec.finish()
            raise

        def announce() -> None:
            print(json.dumps({
                "world": str(sc.world_path),
                "pose": [sc.start.x, sc.start.y, sc.start.yaw_deg],
                "lidar_h": {"model": sc.devices.lidar_h.model, "path": rig.lidar_h_path},
                "lidar_v": {"model": sc.devices.lidar_v.model, "path": rig.lidar_v_path},
                "mavlink": {"companion": rig.link_values()["mavlink"], **rig.stub.describe()},
                "alpha_deg": sc.navigator.alpha_deg,
            }), flush=True)

        serve(rig.loop, [rig.close, rec.finish], stop=stop, ready=announce)
    return 0

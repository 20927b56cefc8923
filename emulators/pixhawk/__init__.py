"""A PX4-like Pixhawk stub and the quadrotor it flies, for the hardware-in-the-loop harness.

- `vehicle.Vehicle`: the plant (mass point, tilt lag, drag, wind, ground, collisions, pose_at);
- `stub.PixhawkStub`: MAVLink 2 on a companion pty and a ground-station UDP link, PX4 semantics;
- `links.make_link`: one factory for `udpout:`, `udpin:` and serial/pty connection strings;
- `impairment.LinkImpairment`: lost, corrupted, late messages, as the stub's `companion_filter`.

Use from the harness::

    vehicle = Vehicle(start=(x, y, z, yaw_rad), seed=1, collision=lambda pos: hit_or_none(pos))
    stub = PixhawkStub(vehicle, companion="/tmp/hil/ttyS1", gcs="udpout:127.0.0.1:14550",
                       position_source="vision", on_companion_message=on_msg,
                       tap={"companion": rec_serial, "gcs": rec_udp},
                       companion_filter=LinkImpairment(rng))  # optional
    stub.attach(loop)          # vehicle (250 Hz physics), links, the stub's streams, filters
    vehicle.pose_at(times)     # (N, 6) x, y, z, roll, pitch, yaw: world ENU, body FLU
    stub.close()               # links closed, pty symlink removed
"""

from emulators.pixhawk.links import LinkError, SerialLink, UdpLink, make_link
from emulators.pixhawk.linkstate import Counters
from emulators.pixhawk.stub import PixhawkStub
from emulators.pixhawk.vehicle import AirframeParams, Command, Vehicle, VehicleState

__all__ = [
    "AirframeParams",
    "Command",
    "Counters",
    "LinkError",
    "PixhawkStub",
    "SerialLink",
    "UdpLink",
    "Vehicle",
    "VehicleState",
    "make_link",
]

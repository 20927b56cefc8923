"""ROS 1 bags: sensor_msgs/LaserScan through rosbags' `AnyReader`, with reference poses from an
Odometry or PoseStamped topic, or else from tf (map/world/odom -> the scanner or base link), wheel
odometry from another Odometry topic and the IMU from a sensor_msgs/Imu topic.

A bag rosbags cannot open through its index (a damaged or missing index, 2010-era definitions
with `roslib/Header`) is read by scanning its chunks (`bagscan`), and the report says so; only
format 2.0 exists for either: older `#ROSRECORD` bags are refused by name.
"""

from __future__ import annotations

import re
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from harness.logs import ros
from harness.logs.bagscan import scan_bag
from harness.logs.model import LaserLog, LogError

OLD_MAGIC = re.compile(rb"#ROS(RECORD|BAG) V(\d+\.\d+)")
# One message as the readers below hand it over: topic, type (ROS 2 spelling), log time ns,
# and a function that decodes it.
Message = tuple[str, str, int, Callable[[], object]]


def read_bag(path: Path, topic: str | None = None) -> LaserLog:
    """Read the LaserScan topic (`topic`, else the first by name) and the reference poses of a bag."""
    _check_version(path)
    with tempfile.TemporaryDirectory(prefix="hil-bag-") as tmp:
        # AnyReader picks the storage by suffix: a bag named otherwise (--format bag) gets one.
        src = path if path.suffix == ".bag" else Path(tmp) / "log.bag"
        if src != path:
            src.symlink_to(path.resolve())
        try:
            reader = AnyReader([src], default_typestore=get_typestore(Stores.ROS1_NOETIC))
            reader.open()
        except Exception as e:  # rosbags raises its own error types per storage  # noqa: BLE001
            return _read_scanned(path, topic, str(e) or type(e).__name__)
        try:
            kinds = {c.topic: c.msgtype for c in reader.connections}
            msgs = ((c.topic, c.msgtype, ns, lambda raw=raw, c=c: reader.deserialize(raw, c.msgtype))
                    for c, ns, raw in reader.messages(connections=[
                        c for c in reader.connections if c.topic in _wanted(path, kinds, topic, [])]))
            return _collect(path, kinds, msgs, topic, [])
        finally:
            reader.close()


def _check_version(path: Path) -> None:
    try:
        with open(path, "rb") as f:
            head = f.read(32)
    except OSError as e:
        raise LogError(f"{path}: cannot read: {e.strerror or e}") from None
    m = OLD_MAGIC.match(head)
    if m is None:
        raise LogError(f"{path}: not a ROS bag (it starts {head[:16]!r}, not #ROSBAG V2.0)")
    if m.group(2) != b"2.0":
        raise LogError(f"{path}: ROS bag format {m.group(2).decode()} "
                       f"({m.group(0).decode()}) is not supported; only 2.0 (ROS's "
                       "`rosbag fix` or `rosbag reindex` migrates an old bag)")


def _read_scanned(path: Path, topic: str | None, why: str) -> LaserLog:
    """The bag read by scanning its chunks, after rosbags' indexed reader said `why`."""
    rec = scan_bag(path)
    if not rec.messages:
        stop = f"; scanning its chunks: {rec.stopped}" if rec.stopped else ""
        raise LogError(f"{path}: not a readable ROS 1 bag: {why}{stop}")
    store = get_typestore(Stores.ROS1_NOETIC)
    kinds = {c.topic: ros.ros2_name(c.msgtype) for c in rec.connections.values()}
    wanted = _wanted(path, kinds, topic, [])
    for c in rec.connections.values():
        kind = ros.ros2_name(c.msgtype)
        if c.topic in wanted and kind not in store.types and c.msgdef:
            try:
                store.register(get_types_from_msg(_modern(c.msgdef), kind))
            except Exception as e:  # a definition rosbags cannot parse  # noqa: BLE001
                raise LogError(f"{path}: topic {c.topic}: bad message definition of "
                               f"{c.msgtype}: {e}") from None
    notes = [f"read without the bag's index ({why}) by scanning its chunks"
             + (f"; stopped at {rec.stopped}" if rec.stopped else "")]
    conns = rec.connections

    def msgs() -> Iterable[Message]:
        for cid, ns, raw in sorted(rec.messages, key=lambda m: m[1]):
            c = conns.get(cid)
            if c is None or c.topic not in wanted:
                continue
            kind = kinds[c.topic]
            yield c.topic, kind, ns, lambda raw=raw, kind=kind: store.deserialize_ros1(raw, kind)

    return _collect(path, kinds, msgs(), topic, notes)


def _modern(msgdef: str) -> str:
    """A definition with pre-Fuerte `roslib/Header` spelled `std_msgs/Header` (the same fields)."""
    return re.sub(r"\broslib/Header\b", "std_msgs/Header", msgdef)


def _wanted(path: Path, kinds: dict[str, str], topic: str | None, notes: list[str]) -> set[str]:
    t = _topics(path, kinds, topic, notes)
    return {x for x in (t["scan"], t["pose"], t["odom"], t["imu"]) if x} | set(t["tf"])


def _topics(path: Path, kinds: dict[str, str], topic: str | None, notes: list[str]) -> dict:
    pose = ros.pick_pose_topic([t for t, k in kinds.items() if k in ros.POSE_TYPES])
    return {
        "scan": ros.pick_scan_topic(path, [t for t, k in kinds.items() if k == ros.LASER_SCAN],
                                    kinds, topic, notes),
        "pose": pose,
        "odom": ros.pick_odometry_topic([t for t, k in kinds.items() if k == ros.ODOMETRY], pose),
        "imu": next(iter(sorted(t for t, k in kinds.items() if k == ros.IMU)), None),
        "tf": [t for t, k in kinds.items() if k in ros.TF_TYPES],
    }


def _collect(path: Path, kinds: dict[str, str], messages: Iterable[Message], topic: str | None,
             notes: list[str]) -> LaserLog:
    t = _topics(path, kinds, topic, notes)
    scans, poses, odom, imu = [], [], [], []
    chains: dict[tuple[str, str], list] = {}
    frame = ""
    for name, kind, log_ns, decode in messages:
        try:
            msg = decode()
        except Exception as e:  # a truncated or foreign message  # noqa: BLE001
            raise LogError(f"{path}: topic {name}: cannot decode a {kind} "
                           f"at {log_ns * 1e-9:.6f} s: {e}") from None
        if name == t["scan"]:
            scans.append(ros.scan_from_msg(msg, log_ns))
            frame = frame or msg.header.frame_id  # type: ignore[attr-defined]
        elif name == t["pose"]:
            poses.append(ros.pose_row(msg, kind, log_ns))
        elif name == t["odom"]:
            odom.append(ros.pose_row(msg, ros.ODOMETRY, log_ns))
        elif name == t["imu"]:
            imu.append(ros.imu_row(msg, log_ns))
        elif name in t["tf"]:
            for parent, child, row in ros.tf_rows(msg, log_ns):
                chains.setdefault((parent, child), []).append(row)
    log = LaserLog(path, scans, notes=notes, scan_topic=t["scan"])
    ros.add_sensors(log, odom, t["odom"], imu, t["imu"])
    if poses:
        log.poses, log.pose_topic = np.asarray(poses, dtype=float), t["pose"] or ""
    elif (got := ros.pick_tf(chains, frame)) is not None:
        log.pose_topic, log.poses = got
    return log

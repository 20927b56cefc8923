"""MCAP files: sensor_msgs/LaserScan in ROS 1 (`ros1`) or ROS 2 (`cdr`) encoding, decoded with
the rosbags typestore, and our own recordings' Foxglove protobuf channels (`/lidar_h/scan`, a
foxglove.LaserScan, with `/truth/pose`, a foxglove.PoseInFrame, as the reference).

Named `mcapfile` so that `import mcap` inside this package still means the library.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.LaserScan_pb2 import LaserScan as FoxScan
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from mcap.exceptions import McapError
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from harness.logs import ros
from harness.logs.model import LaserLog, LogError, Scan

# Our recordings' horizontal channel (harness/record.py), replayed by default when present.
OWN_SCAN_TOPIC = "/lidar_h/scan"
# Our recordings do not carry the range limits: those of the UTM-30LX they emulate.
OWN_RANGE_MIN_M, OWN_RANGE_MAX_M = 0.023, 60.0
FOX_SCAN = "foxglove.LaserScan"
FOX_POSES = {"foxglove.PoseInFrame": PoseInFrame}


def _kind(schema: object, channel: object) -> str:
    """A channel's message type in one spelling: ROS 2 names for ROS, the schema name else."""
    name = schema.name if schema is not None else ""  # type: ignore[attr-defined]
    if channel.message_encoding in ("ros1", "cdr"):  # type: ignore[attr-defined]
        return ros.ros2_name(name)
    return name


class _Decoder:
    def __init__(self) -> None:
        self._ros1 = get_typestore(Stores.ROS1_NOETIC)
        self._ros2 = get_typestore(Stores.ROS2_HUMBLE)

    def learn(self, encoding: str, kind: str, schema_text: str) -> None:
        """Register a type the stock typestore lacks (tf2_msgs is not in rosbags' ROS 1 store)
        from the definition the file carries."""
        store = self._ros1 if encoding == "ros1" else self._ros2
        if kind not in store.types and schema_text:
            store.register(get_types_from_msg(schema_text, kind))

    def ros(self, data: bytes, encoding: str, kind: str) -> object:
        if encoding == "ros1":
            return self._ros1.deserialize_ros1(data, kind)
        return self._ros2.deserialize_cdr(data, kind)


def _fox_scan(data: bytes, log_ns: int) -> Scan:
    m = FoxScan()
    m.ParseFromString(data)
    n = len(m.ranges)
    inc = (m.end_angle - m.start_angle) / (n - 1) if n > 1 else 0.0
    t = m.timestamp.ToNanoseconds() * 1e-9 or log_ns * 1e-9
    return Scan(t, m.start_angle, inc, OWN_RANGE_MIN_M, OWN_RANGE_MAX_M,
                np.asarray(m.ranges, dtype=float))


def _fox_pose(data: bytes, kind: str, log_ns: int) -> tuple[float, float, float, float]:
    m = FOX_POSES[kind]()
    m.ParseFromString(data)
    p, q = m.pose.position, m.pose.orientation
    t = m.timestamp.ToNanoseconds() * 1e-9 or log_ns * 1e-9
    return (t, p.x, p.y, ros.yaw_of(q))


def _recorded_alpha(reader: object) -> float | None:
    """The alpha a harness run was flown with (its "navigator" metadata record), if any."""
    for m in reader.iter_metadata():  # type: ignore[attr-defined]
        if m.name == "navigator" and "alpha" in m.metadata:
            try:
                return float(m.metadata["alpha"])
            except ValueError:
                return None
    return None


def read_mcap(path: Path, topic: str | None = None) -> LaserLog:
    """Read the LaserScan channel (`topic`, else `/lidar_h/scan`, else the first by name) and the reference
    poses of an MCAP file."""
    try:
        f = open(path, "rb")
    except OSError as e:
        raise LogError(f"{path}: cannot open: {e.strerror or e}") from None
    with f:
        try:
            reader = make_reader(f)
            summary = reader.get_summary()
        except (McapError, ValueError, EOFError) as e:
            raise LogError(f"{path}: not a readable MCAP file: {e}") from None
        if summary is None:
            raise LogError(f"{path}: MCAP file without a summary (unfinished recording?); "
                           "rewrite it with `mcap recover`")
        notes: list[str] = []
        kinds: dict[str, str] = {}
        encodings: dict[str, str] = {}
        for ch in summary.channels.values():
            kinds[ch.topic] = _kind(summary.schemas.get(ch.schema_id), ch)
            encodings[ch.topic] = ch.message_encoding
        scan_topics = [t for t, k in kinds.items() if k in (ros.LASER_SCAN, FOX_SCAN)]
        if topic is None and OWN_SCAN_TOPIC in scan_topics:
            topic = OWN_SCAN_TOPIC
        scan_topic = ros.pick_scan_topic(path, scan_topics, kinds, topic, notes)
        pose_topic = ros.pick_pose_topic([
            t for t, k in kinds.items()
            if (k in ros.POSE_TYPES or k in FOX_POSES) and "estimate" not in t.lower()])
        odom_topic = ros.pick_odometry_topic([t for t, k in kinds.items() if k == ros.ODOMETRY], pose_topic)
        imu_topic = next(iter(sorted(t for t, k in kinds.items() if k == ros.IMU)), None)
        tf_topics = [t for t, k in kinds.items() if k in ros.TF_TYPES]
        wanted = [scan_topic, *tf_topics, *(t for t in (pose_topic, odom_topic, imu_topic) if t)]
        dec = _Decoder()
        for ch in summary.channels.values():
            sch = summary.schemas.get(ch.schema_id)
            if ch.topic in wanted and ch.message_encoding in ("ros1", "cdr") and sch is not None:
                try:
                    dec.learn(ch.message_encoding, kinds[ch.topic], sch.data.decode(errors="replace"))
                except Exception as e:  # a definition rosbags cannot parse  # noqa: BLE001
                    raise LogError(f"{path}: topic {ch.topic}: bad {sch.encoding} schema "
                                   f"{sch.name}: {e}") from None
        scans: list[Scan] = []
        poses: list[tuple[float, float, float, float]] = []
        odom: list[tuple[float, float, float, float]] = []
        imu: list[tuple[float, float, float, float]] = []
        chains: dict[tuple[str, str], list] = {}
        frame = ""
        try:
            for _schema, ch, msg in reader.iter_messages(topics=wanted):
                kind, enc = kinds[ch.topic], encodings[ch.topic]
                try:
                    if kind == FOX_SCAN:
                        scans.append(_fox_scan(msg.data, msg.log_time))
                    elif kind in FOX_POSES:
                        poses.append(_fox_pose(msg.data, kind, msg.log_time))
                    else:
                        m = dec.ros(msg.data, enc, kind)
                        if ch.topic == scan_topic:
                            scans.append(ros.scan_from_msg(m, msg.log_time))
                            frame = frame or m.header.frame_id  # type: ignore[attr-defined]
                        elif ch.topic == pose_topic:
                            poses.append(ros.pose_row(m, kind, msg.log_time))
                        elif ch.topic == odom_topic:
                            odom.append(ros.pose_row(m, ros.ODOMETRY, msg.log_time))
                        elif ch.topic == imu_topic:
                            imu.append(ros.imu_row(m, msg.log_time))
                        else:
                            for parent, child, row in ros.tf_rows(m, msg.log_time):
                                chains.setdefault((parent, child), []).append(row)
                except LogError:
                    raise
                except Exception as e:  # a truncated or foreign message  # noqa: BLE001
                    raise LogError(f"{path}: topic {ch.topic}: cannot decode a {kind} "
                                   f"({enc}) at {msg.log_time * 1e-9:.6f} s: {e}") from None
            alpha = _recorded_alpha(reader)
        except (McapError, EOFError) as e:
            raise LogError(f"{path}: damaged MCAP file: {e}") from None
    # Our recorder writes a scan when its revolution ends (harness/rig.py); ROS stamps the first beam.
    stamp = "end" if kinds[scan_topic] == FOX_SCAN else "first"
    log = LaserLog(path, scans, notes=notes, scan_topic=scan_topic, stamp=stamp, alpha_deg=alpha)
    ros.add_sensors(log, odom, odom_topic, imu, imu_topic)
    if poses:
        log.poses, log.pose_topic = np.asarray(poses, dtype=float), pose_topic or ""
    elif (got := ros.pick_tf(chains, frame)) is not None:
        log.pose_topic, log.poses = got
    return log

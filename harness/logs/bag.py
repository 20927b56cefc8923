"""ROS 1 bags: sensor_msgs/LaserScan through rosbags' `AnyReader`, with reference poses from an
Odometry or PoseStamped topic, or else from tf (map/world/odom -> the scanner or base link)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from harness.logs import ros
from harness.logs.model import LaserLog, LogError


def read_bag(path: Path, topic: str | None = None) -> LaserLog:
    """Read the LaserScan topic (`topic`, else the first by name) and the reference poses of a bag."""
    with tempfile.TemporaryDirectory(prefix="hil-bag-") as tmp:
        # AnyReader picks the storage by suffix: a bag named otherwise (--format bag) gets one.
        src = path if path.suffix == ".bag" else Path(tmp) / "log.bag"
        if src != path:
            src.symlink_to(path.resolve())
        return _read(path, src, topic)


def _read(path: Path, src: Path, topic: str | None) -> LaserLog:
    try:
        reader = AnyReader([src], default_typestore=get_typestore(Stores.ROS1_NOETIC))
        reader.open()
    except Exception as e:  # rosbags raises its own error types per storage  # noqa: BLE001
        raise LogError(f"{path}: not a readable ROS 1 bag: {e}") from None
    notes: list[str] = []
    try:
        kinds = {c.topic: c.msgtype for c in reader.connections}
        scan_topic = ros.pick_scan_topic(
            path, [t for t, k in kinds.items() if k == ros.LASER_SCAN], kinds, topic, notes)
        pose_topic = ros.pick_pose_topic([t for t, k in kinds.items() if k in ros.POSE_TYPES])
        tf_topics = [t for t, k in kinds.items() if k in ros.TF_TYPES]
        wanted = {scan_topic, *tf_topics, *([pose_topic] if pose_topic else [])}
        conns = [c for c in reader.connections if c.topic in wanted]
        scans, poses = [], []
        chains: dict[tuple[str, str], list] = {}
        frame = ""
        for conn, log_ns, raw in reader.messages(connections=conns):
            try:
                msg = reader.deserialize(raw, conn.msgtype)
            except Exception as e:  # a truncated or foreign message  # noqa: BLE001
                raise LogError(f"{path}: topic {conn.topic}: cannot decode a {conn.msgtype} "
                               f"at {log_ns * 1e-9:.6f} s: {e}") from None
            if conn.topic == scan_topic:
                scans.append(ros.scan_from_msg(msg, log_ns))
                frame = frame or msg.header.frame_id
            elif conn.topic == pose_topic:
                poses.append(ros.pose_row(msg, conn.msgtype, log_ns))
            else:
                for parent, child, row in ros.tf_rows(msg, log_ns):
                    chains.setdefault((parent, child), []).append(row)
    finally:
        reader.close()
    log = LaserLog(path, scans, notes=notes, scan_topic=scan_topic)
    if poses:
        log.poses, log.pose_topic = np.asarray(poses, dtype=float), pose_topic or ""
    elif (got := ros.pick_tf(chains, frame)) is not None:
        log.pose_topic, log.poses = got
    return log

"""What the ROS readers (bag and MCAP) share: message type names, LaserScan, pose, odometry and
IMU messages decoded by the rosbags typestore into `Scan`s and rows, and the choice of topics."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from harness.logs.model import LaserLog, LogError, Scan

LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
IMU = "sensor_msgs/msg/Imu"
POSE_TYPES = (ODOMETRY, POSE_STAMPED)
# Topic names that say "this is the reference", best first, when a log has several pose topics.
REFERENCE_HINTS = ("truth", "ground", "reference", "gt", "mocap", "vicon", "map", "pose", "odom")
# tf parents taken as a reference frame, best first (REP-105).
TF_PARENTS = ("map", "world", "odom")
TF_CHILDREN = ("base_link", "base_footprint")


def ros2_name(name: str) -> str:
    """`sensor_msgs/LaserScan` (ROS 1 spelling) -> `sensor_msgs/msg/LaserScan`."""
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name


def stamp_s(header: object, fallback_ns: int) -> float:
    """A header's stamp in seconds; the log time when the stamp is zero (never set)."""
    st = header.stamp  # type: ignore[attr-defined]
    sec = getattr(st, "sec", None)
    nsec = getattr(st, "nanosec", None)
    t = (sec or 0) + (nsec or 0) * 1e-9
    return t if t > 0 else fallback_ns * 1e-9


def scan_sweep(msg: object) -> tuple[float | None, str]:
    """One revolution of the sensor as a LaserScan says it: time_increment (between beams) times
    the beams in a revolution, else scan_time (the driver's time between scans, its motor's
    period however the log was thinned); (None, "") when both are zero."""
    inc = abs(float(getattr(msg, "time_increment", 0.0)))
    step = abs(float(msg.angle_increment))  # type: ignore[attr-defined]
    if inc > 0 and step > 0 and math.isfinite(inc):
        return inc * 2 * math.pi / step, "LaserScan time_increment"
    st = float(getattr(msg, "scan_time", 0.0))
    if st > 0 and math.isfinite(st):
        return st, "LaserScan scan_time"
    return None, ""


def scan_from_msg(msg: object, log_ns: int) -> Scan:
    m = msg
    sweep, said = scan_sweep(m)
    return Scan(
        t=stamp_s(m.header, log_ns),  # type: ignore[attr-defined]
        angle_min=float(m.angle_min),  # type: ignore[attr-defined]
        angle_increment=float(m.angle_increment),  # type: ignore[attr-defined]
        range_min=float(m.range_min),  # type: ignore[attr-defined]
        range_max=float(m.range_max),  # type: ignore[attr-defined]
        ranges=np.asarray(m.ranges, dtype=float).copy(),  # type: ignore[attr-defined]
        sweep_s=sweep,
        sweep_from=said,
    )


def yaw_of(q: object) -> float:
    """Heading of a quaternion (x, y, z, w fields)."""
    x, y, z, w = (float(getattr(q, k)) for k in ("x", "y", "z", "w"))
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def pose_row(msg: object, msgtype: str, log_ns: int) -> tuple[float, float, float, float]:
    """(t, x, y, yaw) of an Odometry or PoseStamped message."""
    pose = msg.pose.pose if msgtype == ODOMETRY else msg.pose  # type: ignore[attr-defined]
    p = pose.position
    return (stamp_s(msg.header, log_ns), float(p.x), float(p.y), yaw_of(pose.orientation))  # type: ignore[attr-defined]


def tf_rows(msg: object, log_ns: int) -> list[tuple[str, str, tuple[float, float, float, float]]]:
    """(parent, child, (t, x, y, yaw)) for each transform of a TFMessage."""
    out = []
    for tr in msg.transforms:  # type: ignore[attr-defined]
        tt = tr.transform.translation
        row = (stamp_s(tr.header, log_ns), float(tt.x), float(tt.y), yaw_of(tr.transform.rotation))
        out.append((tr.header.frame_id.lstrip("/"), tr.child_frame_id.lstrip("/"), row))
    return out


def pick_scan_topic(path: Path, scans: list[str], all_topics: dict[str, str],
                    topic: str | None, notes: list[str]) -> str:
    """The LaserScan topic to replay: the one asked for, else the first by name (`hil
    replay-log --topic` documents that default; `notes` says which were left out)."""
    if topic is not None:
        if topic in scans:
            return topic
        if topic in all_topics:
            raise LogError(f"{path}: topic {topic} is a {all_topics[topic]}, not a LaserScan")
        have = ", ".join(sorted(scans)) or "none"
        raise LogError(f"{path}: no topic {topic} (LaserScan topics in the log: {have})")
    if not scans:
        have = ", ".join(f"{t} ({k})" for t, k in sorted(all_topics.items())) or "none"
        raise LogError(f"{path}: no sensor_msgs/LaserScan topic (topics: {have})")
    chosen = sorted(scans)[0]
    if len(scans) > 1:
        notes.append(f"several LaserScan topics ({', '.join(sorted(scans))}): replaying "
                     f"{chosen}; choose another with --topic")
    return chosen


def pick_pose_topic(topics: list[str]) -> str | None:
    """The reference pose topic: the one whose name says so first, else the first by name."""
    if not topics:
        return None

    def rank(t: str) -> tuple[int, str]:
        low = t.lower()
        hits = [i for i, h in enumerate(REFERENCE_HINTS) if h in low]
        return (hits[0] if hits else len(REFERENCE_HINTS), t)

    return sorted(topics, key=rank)[0]


def pick_tf(chains: dict[tuple[str, str], list[tuple[float, float, float, float]]],
            scan_frame: str) -> tuple[str, np.ndarray] | None:
    """From tf, the transform of the scanner (or base link) in the best reference frame."""
    children = (scan_frame.lstrip("/"), *TF_CHILDREN)
    for parent in TF_PARENTS:
        for child in children:
            rows = chains.get((parent, child))
            if rows:
                return f"tf {parent} -> {child}", np.asarray(rows, dtype=float)
    return None


def imu_row(msg: object, log_ns: int) -> tuple[float, float, float, float]:
    """(t, roll, pitch, yaw rate) of an Imu message; roll and pitch nan when it says it has no
    orientation (orientation_covariance[0] == -1, REP-145) or the quaternion is zero."""
    q = msg.orientation  # type: ignore[attr-defined]
    qx, qy, qz, qw = (float(getattr(q, k)) for k in ("x", "y", "z", "w"))
    cov = np.asarray(msg.orientation_covariance, dtype=float)  # type: ignore[attr-defined]
    roll = pitch = math.nan
    if not (len(cov) and cov[0] == -1.0) and qx * qx + qy * qy + qz * qz + qw * qw > 0.5:
        roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        pitch = math.asin(max(-1.0, min(1.0, 2.0 * (qw * qy - qz * qx))))
    wz = float(msg.angular_velocity.z)  # type: ignore[attr-defined]
    return (stamp_s(msg.header, log_ns), roll, pitch, wz)  # type: ignore[attr-defined]


def pick_odometry_topic(topics: list[str], reference: str | None) -> str | None:
    """The wheel odometry: an Odometry topic that is not the reference, "odom" in its name first."""
    rest = sorted(t for t in topics if t != reference)
    if not rest:
        return None
    return sorted(rest, key=lambda t: "odom" not in t.lower())[0]


def add_sensors(log: LaserLog, odom: list, odom_topic: str | None, imu: list,
                imu_topic: str | None) -> None:
    """Attach the odometry and IMU rows read from their topics (at least two of each)."""
    if len(odom) >= 2 and odom_topic:
        log.odometry, log.odometry_topic = np.asarray(odom, dtype=float), odom_topic
    if len(imu) >= 2 and imu_topic:
        log.imu, log.imu_topic = np.asarray(imu, dtype=float), imu_topic

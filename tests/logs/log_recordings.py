"""Small recordings the log tests generate themselves: a UTM-30LX-like scan of a simulated room
cast along a known path (3 m straight, then a left turn), written as a ROS 1 bag, an MCAP (ROS 2
cdr, or ROS 1), a CARMEN ROBOTLASER1 log and one of our own Foxglove MCAP recordings."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.writer import Writer as McapWriter
from rosbags.rosbag1 import Writer as BagWriter
from rosbags.typesys import Stores, get_typestore

from harness.fixtures import REPO
from harness.frames import MOUNT_H
from harness.raycast import ScannerView
from harness.world.model import Box, Wall, World

# The development log: a public office log in the shared data beside the checkout, never
# shipped; the tests that replay it skip where it is absent.
DEV_LOG = REPO.parent / "shared" / "data" / "freiburg079-first2100.log.gz"
T0 = 1_700_000_000.0  # recordings carry epoch times
RATE_HZ = 10.0
DURATION_S = 10.0
ANGLE_MIN = -math.radians(135.0)
ANGLE_INC = 2 * math.pi / 1440  # 0.25 degree, as a UTM-30LX
BEAMS = 1081
RANGE_MIN, RANGE_MAX = 0.023, 30.0
FLIGHT_Z = 1.0
SCAN_FRAME = "laser"


def room() -> World:
    """An 8 m x 6 m room (walls at multiples of 90 degrees) with a doorway that opens onto
    nothing (no-return beams) and two boxes that make corners."""
    def wall(i: int, p0: tuple[float, float], p1: tuple[float, float]) -> Wall:
        return Wall(f"w{i}", p0, p1, 0.0, 3.0)

    walls = (wall(0, (0, 0), (8, 0)), wall(1, (8, 0), (8, 2.5)), wall(2, (8, 3.5), (8, 6)),
             wall(3, (8, 6), (0, 6)), wall(4, (0, 6), (0, 0)))
    boxes = (Box("b0", (5.5, 4.6), (1.2, 0.8), 0.0, 0.0, 2.0),
             Box("b1", (1.2, 4.8), (0.6, 0.6), 0.0, 0.0, 2.0))
    return World(name="log room", walls=walls, boxes=boxes, ceiling_m=3.0)


def path_pose(t: float) -> tuple[float, float, float]:
    """x, y, yaw at `t` s from the start: 3 m straight at 0.5 m/s along yaw0, then a 90 degree
    left turn in 3 s while creeping forward at 0.2 m/s, then still."""
    x, y, yaw = 1.5, 1.5, 0.15
    v1 = 0.5
    t1 = min(t, 6.0)
    x, y = x + v1 * t1 * math.cos(yaw), y + v1 * t1 * math.sin(yaw)
    if t > 6.0:
        # Integrate the turn finely: a constant-rate arc, in closed form.
        w, v2 = math.radians(90.0) / 3.0, 0.2
        tt = min(t, 9.0) - 6.0
        x += v2 / w * (math.sin(yaw + w * tt) - math.sin(yaw))
        y -= v2 / w * (math.cos(yaw + w * tt) - math.cos(yaw))
        yaw += w * tt
    return x, y, yaw


@dataclass
class SimLog:
    times: np.ndarray  # (N,) epoch seconds
    ranges: np.ndarray  # (N, BEAMS) metres, inf for no return
    poses: np.ndarray  # (N, 4) t, x, y, yaw


def poses_at(times: np.ndarray) -> np.ndarray:
    """(N, 6) vehicle poses x, y, z, roll, pitch, yaw at `times` (s from the start)."""
    rows = [path_pose(float(t)) for t in np.ravel(times)]
    out = np.zeros((len(rows), 6))
    out[:, :2] = [(x, y) for x, y, _ in rows]
    out[:, 2] = FLIGHT_Z
    out[:, 5] = [yaw for _, _, yaw in rows]
    return out


def simulate(rate_hz: float = RATE_HZ, duration_s: float = DURATION_S,
             angle_min: float = ANGLE_MIN, angle_inc: float = ANGLE_INC,
             beams: int = BEAMS, sweep_s: float | None = None) -> SimLog:
    """Scans as a real sweep takes them: beam i (step i of a UTM-30LX, AMIN = 0) at i / 1440 of
    a revolution after the first, one revolution taking `sweep_s` (default: the scan period, a
    scanner sending every revolution), so motion bends the scan as it bends a real one. Each
    scan is stamped with its first beam's time (sensor_msgs/LaserScan's convention) and the
    reference pose is the one at that time."""
    world = room()
    angles = angle_min + angle_inc * np.arange(beams)
    period = 1.0 / rate_hz
    sweep = period if sweep_s is None else sweep_s
    view = ScannerView(world, MOUNT_H, poses_at)
    n = int(round(duration_s * rate_hz)) + 1
    times, ranges, poses = [], [], []
    for k in range(n):
        t = k * period
        beam_t = t + np.arange(beams) * (angle_inc / (2 * math.pi)) * sweep
        r, _weak = view.cast(beam_t, angles)
        r = np.where(r > RANGE_MAX, np.inf, r)
        x, y, yaw = path_pose(t)
        times.append(T0 + t)
        ranges.append(r)
        poses.append((T0 + t, x, y, yaw))
    return SimLog(np.array(times), np.array(ranges), np.array(poses))


def _stamp(ts: object, t: float, ros1: bool) -> object:
    sec = int(math.floor(t))
    time_t = ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((t - sec) * 1e9)))
    header = ts.types["std_msgs/msg/Header"]
    return header(seq=0, stamp=time_t, frame_id=SCAN_FRAME) if ros1 else header(stamp=time_t, frame_id=SCAN_FRAME)


def scan_msg(ts: object, sim: SimLog, k: int, ros1: bool) -> object:
    return ts.types["sensor_msgs/msg/LaserScan"](
        header=_stamp(ts, sim.times[k], ros1), angle_min=ANGLE_MIN,
        angle_max=ANGLE_MIN + (BEAMS - 1) * ANGLE_INC, angle_increment=ANGLE_INC,
        time_increment=0.0, scan_time=1.0 / RATE_HZ, range_min=RANGE_MIN, range_max=RANGE_MAX,
        ranges=sim.ranges[k].astype(np.float32), intensities=np.zeros(0, dtype=np.float32))


def _pose(ts: object, x: float, y: float, yaw: float) -> object:
    t = ts.types
    return t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=x, y=y, z=FLIGHT_Z),
        orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))


def _pose_stamped(ts: object, row: np.ndarray, ros1: bool) -> object:
    return ts.types["geometry_msgs/msg/PoseStamped"](header=_stamp(ts, row[0], ros1),
                                                     pose=_pose(ts, *row[1:]))


def _odometry(ts: object, row: np.ndarray, ros1: bool) -> object:
    t = ts.types
    zero = t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    return t["nav_msgs/msg/Odometry"](
        header=_stamp(ts, row[0], ros1), child_frame_id="base_link",
        pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(ts, *row[1:]), covariance=np.zeros(36)),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            twist=t["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=np.zeros(36)))


def write_bag(sim: SimLog, path: Path, scan_topic: str = "/scan",
              extra_scan_topic: str | None = None) -> Path:
    """A ROS 1 bag: LaserScan on `scan_topic` (and on `extra_scan_topic` too when given),
    PoseStamped on /ground_truth, and an Odometry on /odom that is *not* the reference (the
    reader must prefer the truth topic)."""
    ts = get_typestore(Stores.ROS1_NOETIC)
    with BagWriter(path) as w:
        c_scan = w.add_connection(scan_topic, "sensor_msgs/msg/LaserScan", typestore=ts)
        c_gt = w.add_connection("/ground_truth", "geometry_msgs/msg/PoseStamped", typestore=ts)
        c_odom = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        c_extra = (w.add_connection(extra_scan_topic, "sensor_msgs/msg/LaserScan", typestore=ts)
                   if extra_scan_topic else None)
        for k in range(len(sim.times)):
            ns = int(round(sim.times[k] * 1e9))
            drift = sim.poses[k].copy()
            drift[1] += 0.01 * k  # odometry drifts
            w.write(c_odom, ns, ts.serialize_ros1(_odometry(ts, drift, True), "nav_msgs/msg/Odometry"))
            w.write(c_gt, ns, ts.serialize_ros1(_pose_stamped(ts, sim.poses[k], True), "geometry_msgs/msg/PoseStamped"))
            data = ts.serialize_ros1(scan_msg(ts, sim, k, True), "sensor_msgs/msg/LaserScan")
            w.write(c_scan, ns, data)
            if c_extra is not None:
                w.write(c_extra, ns, data)
    return path


def write_mcap(sim: SimLog, path: Path, encoding: str = "cdr") -> Path:
    """An MCAP: LaserScan on /scan and Odometry on /ground_truth/odom, in ROS 2 `cdr` or ROS 1
    `ros1` encoding."""
    ros1 = encoding == "ros1"
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    ser = ts.serialize_ros1 if ros1 else ts.serialize_cdr

    def schema(w: McapWriter, name: str) -> int:
        text = ts.generate_msgdef(name)[0]
        spelled = name.replace("/msg/", "/") if ros1 else name
        return w.register_schema(name=spelled, encoding="ros1msg" if ros1 else "ros2msg",
                                 data=text.encode())

    with open(path, "wb") as f:
        w = McapWriter(f)
        w.start(profile="ros1" if ros1 else "ros2", library="tests/logs")
        s_scan, s_odom = schema(w, "sensor_msgs/msg/LaserScan"), schema(w, "nav_msgs/msg/Odometry")
        c_scan = w.register_channel("/scan", encoding, s_scan)
        c_odom = w.register_channel("/ground_truth/odom", encoding, s_odom)
        for k in range(len(sim.times)):
            ns = int(round(sim.times[k] * 1e9))
            w.add_message(c_odom, log_time=ns, publish_time=ns,
                          data=bytes(ser(_odometry(ts, sim.poses[k], ros1), "nav_msgs/msg/Odometry")))
            w.add_message(c_scan, log_time=ns, publish_time=ns,
                          data=bytes(ser(scan_msg(ts, sim, k, ros1), "sensor_msgs/msg/LaserScan")))
        w.finish()
    return path


def write_foxglove(sim: SimLog, path: Path) -> Path:
    """One of our own recordings (harness/record.py): /lidar_h/scan and /truth/pose, plus a
    vertical scan channel the reader must leave alone."""
    from harness.record import Recorder

    rec = Recorder(path, {"navigator": {"alpha": "90"}})  # as `hil run` records it
    end = ANGLE_MIN + (BEAMS - 1) * ANGLE_INC
    period = 1.0 / RATE_HZ
    for k in range(len(sim.times)):
        t = sim.times[k] + period  # the rig writes a scan when its revolution ends
        _, x, y, yaw = sim.poses[k]
        rec.pose("/truth/pose", sim.times[k], "world", (x, y, FLIGHT_Z), (0.0, 0.0, yaw))
        r = np.where(np.isfinite(sim.ranges[k]), sim.ranges[k], 0.0)
        rec.laser_scan("/lidar_h/scan", t, "lidar_h", ANGLE_MIN, end, r.tolist())
        rec.laser_scan("/lidar_v/scan", t, "lidar_v", -2.0, 2.0, [1.0] * 10)
    rec.finish()
    return path


def write_carmen(sim: SimLog, path: Path, raw: bool = False) -> Path:
    """A corrected CARMEN log: ROBOTLASER1 lines whose laser pose fields are the reference and
    whose robot pose fields are drifting odometry; no-return written as max_range. With `raw`,
    RAWLASER1 lines instead: scans without any pose. The laser type is CARMEN's HOKUYO_URG (2):
    a 600 rpm Hokuyo, the sweep of `simulate()` at its default 10 Hz."""
    lines = ["# CARMEN Logfile", "# file format is one of the following:",
             "# ROBOTLASER1 laser_type start_angle field_of_view angular_resolution maximum_range "
             "accuracy remission_mode num_readings [range_readings] num_remissions "
             "laser_pose_x laser_pose_y laser_pose_theta robot_pose_x robot_pose_y "
             "robot_pose_theta laser_tv laser_rv forward_safety_dist side_safty_dist "
             "turn_axis timestamp hostname logger_timestamp",
             "PARAM robot_front_laser_max 30.0 nohost 0.0"]
    fov = (BEAMS - 1) * ANGLE_INC
    for k in range(len(sim.times)):
        t, x, y, yaw = sim.poses[k]
        r = np.where(np.isfinite(sim.ranges[k]), sim.ranges[k], RANGE_MAX)
        readings = " ".join(f"{v:.4f}" for v in r)
        if raw:
            lines.append(f"RAWLASER1 2 {ANGLE_MIN:.9f} {fov:.9f} {ANGLE_INC:.12f} {RANGE_MAX:.1f} "
                         f"0.01 0 {BEAMS} {readings} 0 {t:.6f} simhost {t + 0.001:.6f}")
            continue
        lines.append(
            f"ROBOTLASER1 2 {ANGLE_MIN:.9f} {fov:.9f} {ANGLE_INC:.12f} {RANGE_MAX:.1f} 0.01 0 "
            f"{BEAMS} {readings} 0 {x:.6f} {y:.6f} {yaw:.6f} {x + 0.01 * k:.6f} {y:.6f} {yaw:.6f} "
            f"0.0 0.0 0.0 0.0 0.0 {t:.6f} simhost {t + 0.001:.6f}")
        # An odometry line between scans, as loggers write them; the reader skips it.
        lines.append(f"ODOM {x:.6f} {y:.6f} {yaw:.6f} 0 0 0 {t:.6f} simhost {t:.6f}")
    path.write_text("\n".join(lines) + "\n")
    return path


SICK_SWEEP_S = 1.0 / 75.0  # a SICK LMS's mirror turns at 75 Hz, whatever rate a log keeps


def simulate_sick() -> SimLog:
    """The same flight seen by a SICK LMS-like scanner: 181 beams, 1 degree, front half only,
    each scan taken in one 75 Hz revolution."""
    return simulate(angle_min=-math.pi / 2, angle_inc=math.pi / 180, beams=181, sweep_s=SICK_SWEEP_S)


def write_flaser(sim: SimLog, path: Path) -> Path:
    """An old-style CARMEN log of FLASER lines (181 readings; 81.91 m for no return)."""
    lines = []
    for k in range(len(sim.times)):
        t, x, y, yaw = sim.poses[k]
        r = np.where(np.isfinite(sim.ranges[k]), sim.ranges[k], 81.91)
        lines.append(f"FLASER {len(r)} " + " ".join(f"{v:.3f}" for v in r)
                     + f" {x:.6f} {y:.6f} {yaw:.6f} {x:.6f} {y:.6f} {yaw:.6f} {t:.6f} host {t:.6f}")
    path.write_text("\n".join(lines) + "\n")
    return path


WRITERS = {"bag": (write_bag, ".bag"), "mcap": (write_mcap, ".mcap"), "carmen": (write_carmen, ".log")}


def compress(path: Path, suffix: str, name: str | None = None) -> Path:
    """`path` compressed to `path` + `suffix` (".gz" or ".bz2"), or to `name` in its directory."""
    import bz2
    import gzip

    out = path.parent / (name or path.name + suffix)
    opener = gzip.open if suffix == ".gz" else bz2.open
    with opener(out, "wb") as f:
        f.write(path.read_bytes())
    return out


def write_old_bag(sim: SimLog, path: Path, damage_index: bool = True) -> Path:
    """A 2010-era ROS 1 bag: the LaserScan definition spelled with `Header` from `roslib`
    (before std_msgs/Header), and with `damage_index`, the index torn off the end as a recorder
    killed while closing leaves it."""
    ts = get_typestore(Stores.ROS1_NOETIC)
    msgdef, md5 = ts.generate_msgdef("sensor_msgs/msg/LaserScan")
    old = msgdef.replace("std_msgs/Header header", "Header header").replace(
        "MSG: std_msgs/Header", "MSG: roslib/Header")
    with BagWriter(path) as w:
        c = w.add_connection("/base_scan", "sensor_msgs/msg/LaserScan", msgdef=old, md5sum=md5)
        for k in range(len(sim.times)):
            w.write(c, int(round(sim.times[k] * 1e9)),
                    ts.serialize_ros1(scan_msg(ts, sim, k, True), "sensor_msgs/msg/LaserScan"))
    if damage_index:
        data = path.read_bytes()
        path.write_bytes(data[:-80])
    return path


def write_imu_bag(sim: SimLog, path: Path) -> Path:
    """A bag with LaserScan on /scan and sensor_msgs/Imu on /imu at 50 Hz (the path's yaw rate),
    no reference poses."""
    ts = get_typestore(Stores.ROS1_NOETIC)
    t = ts.types
    with BagWriter(path) as w:
        c_scan = w.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=ts)
        c_imu = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=ts)
        rows = []
        for k in range(len(sim.times)):
            rows.append((sim.times[k], c_scan, ts.serialize_ros1(scan_msg(ts, sim, k, True),
                                                                 "sensor_msgs/msg/LaserScan")))
        for tt in np.arange(sim.times[0], sim.times[-1], 0.02):
            rel = tt - T0
            wz = math.radians(30.0) if 6.0 <= rel < 9.0 else 0.0
            v3 = t["geometry_msgs/msg/Vector3"]
            msg = t["sensor_msgs/msg/Imu"](
                header=_stamp(ts, tt, True),
                orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=np.zeros(9), angular_velocity=v3(x=0.0, y=0.0, z=wz),
                angular_velocity_covariance=np.zeros(9), linear_acceleration=v3(x=0.0, y=0.0, z=9.81),
                linear_acceleration_covariance=np.zeros(9))
            rows.append((tt, c_imu, ts.serialize_ros1(msg, "sensor_msgs/msg/Imu")))
        for tt, c, data in sorted(rows, key=lambda r: r[0]):
            w.write(c, int(round(tt * 1e9)), data)
    return path

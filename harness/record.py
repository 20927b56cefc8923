"""One MCAP file per run, with Foxglove's published schemas where one fits.

Channels: laser scans (foxglove.LaserScan), true and estimated poses (foxglove.PoseInFrame) and
their transforms (foxglove.FrameTransform, so Foxglove's 3-D panel places scans in the world),
the floor plan (foxglove.SceneUpdate), setpoints and fault events and the verdict (JSON), text
from the navigator and the autopilot (foxglove.Log), and the raw bytes each way on every serial
and UDP link (schemaless, `application/octet-stream`), which is what `hil replay` re-feeds.

Log times are simulated time in nanoseconds: a run is deterministic and so is its recording.
`finish()` is idempotent and called from the run's cleanup, so the file is finalized even when
the run fails or is interrupted. `read_run` reads one back (replay, report rebuild, tests).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import foxglove
import numpy as np
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.LaserScan_pb2 import LaserScan
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from mcap.reader import make_reader
from mcap_protobuf.schema import build_file_descriptor_set

from emulators.pixhawk.frames import euler_to_quat

RAW_ENCODING = "application/octet-stream"
# The topics a run writes (and `read_run` reads back).
TRUTH = "/truth/pose"
ESTIMATE = "/estimate/pose"
VERDICT = "/verdict"
FAULTS = "/faults"
EVENTS = "/events"
SETPOINT = "/setpoint"
STAMPS = "/estimate/stamps"  # one message at the end: each estimate's own stamp, each scan's time
RAW_PREFIX = "/raw/"  # /raw/<link>/<rx|tx>
ZSTD_LEVEL = 1


def ns(t: float) -> int:
    return max(0, int(round(t * 1e9)))


def _varint(n: int) -> bytes:
    out = bytearray()
    while n >= 0x80:
        out.append(n & 0x7F | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def packed_doubles(field: int, values: np.ndarray) -> bytes:
    """A packed repeated double field as protobuf writes it (nothing when empty)."""
    if not len(values):
        return b""
    data = np.ascontiguousarray(values, dtype="<f8").tobytes()
    return _varint(field << 3 | 2) + _varint(len(data)) + data


def _quat(roll: float, pitch: float, yaw: float) -> Quaternion:
    w, x, y, z = euler_to_quat(roll, pitch, yaw)
    return Quaternion(w=w, x=x, y=y, z=z)


class Recorder:
    def __init__(self, path: str | Path, metadata: dict[str, dict[str, str]] | None = None) -> None:
        self.path = Path(path)
        # Foxglove's SDK writes the file (its MCAP writer is compiled: 4 us a message where the
        # pure-Python writer took 8, and a run records some 26 000), in a context of its own so
        # that runs in one process never share a channel. Compression on this thread: a
        # lockstep run keeps to one core.
        self._ctx = foxglove.Context()
        options = MCAPWriteOptions(compression=MCAPCompression.Zstd, compression_level=ZSTD_LEVEL,
                                   compression_threads=0, profile="")
        try:
            self._w = foxglove.open_mcap(self.path, allow_overwrite=True, context=self._ctx,
                                         writer_options=options)
        except OSError as e:  # the SDK's message does not name the file
            raise type(e)(f"cannot write the recording {self.path}: {e}") from None
        self._schemas: dict[str, foxglove.Schema] = {}
        self._channels: dict[str, object] = {}
        self._finished = False
        self.messages = 0
        for name, data in (metadata or {}).items():
            self._w.write_metadata(name, data)
        self._pose_msg = PoseInFrame(pose=Pose(position=Vector3(), orientation=Quaternion()))
        self._scan_msg = LaserScan()
        self._scan_msg.pose.orientation.w = 1.0
        self._tf_msg = FrameTransform(translation=Vector3(), rotation=Quaternion())

    # --- channels ----------------------------------------------------------------------------

    def _channel(self, topic: str, encoding: str, schema: foxglove.Schema | None) -> object:
        # The context's own channel constructor: the SDK's public `Channel` gives every channel
        # a schema, and the raw links' bytes have none (schema id 0, as MCAP allows).
        if self._finished:
            return None  # nothing is written after `finish` (`_add`), nor a channel opened
        ch = self._ctx._create_channel(topic, message_encoding=encoding, schema=schema,
                                       metadata=None)
        self._channels[topic] = ch
        return ch

    def _proto_channel(self, topic: str, msg: object) -> object:
        ch = self._channels.get(topic)
        if ch is None:
            name = type(msg).DESCRIPTOR.full_name
            schema = self._schemas.get(name)
            if schema is None:
                schema = foxglove.Schema(
                    name=name, encoding="protobuf",
                    data=build_file_descriptor_set(type(msg)).SerializeToString())
                self._schemas[name] = schema
            ch = self._channel(topic, "protobuf", schema)
        return ch

    def _plain_channel(self, topic: str, encoding: str) -> object:
        ch = self._channels.get(topic)
        return ch if ch is not None else self._channel(topic, encoding, None)

    def _add(self, ch: object, t: float, data: bytes) -> None:
        # Each channel numbers its messages from 1, and the file keeps them in the order they
        # came: what `read_run` takes the raw links' interleaving from.
        if not self._finished:
            ch.log(data, ns(t))
            self.messages += 1

    def proto(self, topic: str, t: float, msg: object) -> None:
        self._add(self._proto_channel(topic, msg), t, msg.SerializeToString())

    def json(self, topic: str, t: float, doc: dict) -> None:
        self._add(self._plain_channel(topic, "json"), t, json.dumps(doc).encode())

    def raw(self, link: str, direction: str, t: float, data: bytes) -> None:
        """Bytes on a link, `direction` "rx" (into the device) or "tx" (out of the device)."""
        topic = f"{RAW_PREFIX}{link}/{direction}"
        self._add(self._plain_channel(topic, RAW_ENCODING), t, bytes(data))

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        if not self._finished:
            self._w.write_metadata(name, data)

    # --- domain messages ------------------------------------------------------------------------

    def laser_scan(
        self,
        topic: str,
        t: float,
        frame_id: str,
        start_angle: float,
        end_angle: float,
        ranges: Sequence[float] | np.ndarray,
    ) -> None:
        # Every field but the ranges serialized by protobuf, then the ranges (field 6) appended
        # packed: the bytes of the whole message (protobuf writes fields in number order, and
        # the intensities after them stay empty), without a repeated field of 1081 floats.
        msg = self._scan_msg
        msg.frame_id, msg.start_angle, msg.end_angle = frame_id, start_angle, end_angle
        msg.timestamp.FromNanoseconds(ns(t))
        data = msg.SerializeToString() + packed_doubles(6, np.asarray(ranges, dtype=float))
        self._add(self._proto_channel(topic, msg), t, data)

    def pose(self, topic: str, t: float, frame_id: str, xyz: Sequence[float],
             rpy: Sequence[float]) -> None:
        # One message filled anew each time (every field is set): the bytes of a new one, in
        # half the time at the truth sampler's rate.
        msg = self._pose_msg
        msg.frame_id = frame_id
        p = msg.pose.position
        p.x, p.y, p.z = xyz
        q = msg.pose.orientation
        q.w, q.x, q.y, q.z = euler_to_quat(*rpy)
        msg.timestamp.FromNanoseconds(ns(t))
        self.proto(topic, t, msg)

    def transform(self, t: float, parent: str, child: str, xyz: Sequence[float],
                  rpy: Sequence[float]) -> None:
        msg = self._tf_msg
        msg.parent_frame_id, msg.child_frame_id = parent, child
        p = msg.translation
        p.x, p.y, p.z = xyz
        q = msg.rotation
        q.w, q.x, q.y, q.z = euler_to_quat(*rpy)
        msg.timestamp.FromNanoseconds(ns(t))
        self.proto("/tf", t, msg)

    def floor_plan(self, t: float, boxes: list[tuple[tuple, tuple, float, tuple]]) -> None:
        """The world as cubes: (centre xyz, size xyz, yaw, rgba) each."""
        entity = SceneEntity(id="floor_plan", frame_id="world")
        entity.timestamp.FromNanoseconds(ns(t))
        for centre, size, yaw, rgba in boxes:
            entity.cubes.append(
                CubePrimitive(
                    pose=Pose(position=Vector3(x=centre[0], y=centre[1], z=centre[2]), orientation=_quat(0, 0, yaw)),
                    size=Vector3(x=size[0], y=size[1], z=size[2]),
                    color=Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
                )
            )
        self.proto("/world", t, SceneUpdate(entities=[entity]))

    def log(self, t: float, name: str, text: str, level: int = Log.INFO) -> None:
        msg = Log(level=level, message=text, name=name)
        msg.timestamp.FromNanoseconds(ns(t))
        self.proto("/log", t, msg)

    def finish(self) -> None:
        if self._finished:
            return
        self._finished = True
        try:
            self._w.close()
        finally:
            for ch in self._channels.values():
                ch.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.finish()


@dataclass(frozen=True)
class RawChunk:
    """Bytes on one link in one direction ("rx" into the device, "tx" out of it)."""

    sequence: int  # the message's number on its channel (the file's order is the interleaving)
    link: str
    direction: str
    data: bytes
    t: float


@dataclass
class RunRecord:
    """What `read_run` gives back: metadata, raw link bytes in recorded order, the poses (world
    frame, time order, one per time stamp), the verdict and the faults that fired."""

    metadata: dict[str, dict[str, str]]
    raw: list[RawChunk] = field(default_factory=list)
    poses: dict[str, list[tuple[float, float, float, float, float]]] = field(default_factory=dict)
    verdict: dict | None = None
    faults: list[tuple[float, dict]] = field(default_factory=list)
    stamps: dict | None = None  # {"estimate": [...], "scans": [...]}, seconds

    def link_bytes(self) -> dict[str, bytes]:
        """Every link's bytes each way, concatenated: "lidar_h/rx" -> bytes."""
        out: dict[str, bytearray] = {}
        for c in self.raw:
            out.setdefault(f"{c.link}/{c.direction}", bytearray()).extend(c.data)
        return {k: bytes(v) for k, v in out.items()}


def _yaw(q: Quaternion) -> float:
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def read_run(path: str | Path) -> RunRecord:
    """A run's recording read back."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        rec = RunRecord({m.name: dict(m.metadata) for m in reader.iter_metadata()},
                        poses={TRUTH: [], ESTIMATE: []})
        # In the file's order: the raw links' interleaving (older recordings numbered it across
        # the links, in the same order).
        for _schema, channel, msg in reader.iter_messages(log_time_order=False):
            topic = channel.topic
            if topic.startswith(RAW_PREFIX):
                _, _, link, direction = topic.split("/")
                rec.raw.append(RawChunk(msg.sequence, link, direction, msg.data, msg.log_time / 1e9))
            elif topic in rec.poses:
                p = PoseInFrame.FromString(msg.data)
                rec.poses[topic].append((msg.log_time / 1e9, p.pose.position.x, p.pose.position.y,
                                         p.pose.position.z, _yaw(p.pose.orientation)))
            elif topic == VERDICT:
                rec.verdict = json.loads(msg.data)
            elif topic == FAULTS:
                rec.faults.append((msg.log_time / 1e9, json.loads(msg.data)))
            elif topic == STAMPS:
                rec.stamps = json.loads(msg.data)
    rec.faults.sort(key=lambda f: f[0])  # time order, those at one instant as recorded
    for topic, rows in rec.poses.items():
        rec.poses[topic] = sorted(dict((r[0], r) for r in rows).values())  # time order, no repeats
    return rec

"""The recorder fills one pose and one transform message anew for every sample (the truth
sampler's rate), and appends a scan's ranges to the rest of its message packed: what it writes
must be the bytes of a message built afresh."""

from __future__ import annotations

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.LaserScan_pb2 import LaserScan
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from hypothesis import given
from hypothesis import strategies as st
from mcap.reader import make_reader

from harness.record import ESTIMATE, TRUTH, Recorder, _quat, ns

coord = st.one_of(st.sampled_from([0.0, -0.0]), st.floats(-50, 50))
angle = st.one_of(st.sampled_from([0.0, -0.0]), st.floats(-4, 4))
sample = st.tuples(st.floats(0, 1e3), st.tuples(coord, coord, coord),
                   st.tuples(angle, angle, angle))


def _fresh_pose(t: float, xyz: tuple, rpy: tuple) -> bytes:
    msg = PoseInFrame(frame_id="world", pose=Pose(position=Vector3(x=xyz[0], y=xyz[1], z=xyz[2]),
                                                  orientation=_quat(*rpy)))
    msg.timestamp.FromNanoseconds(ns(t))
    return msg.SerializeToString()


def _fresh_tf(t: float, xyz: tuple, rpy: tuple) -> bytes:
    msg = FrameTransform(parent_frame_id="world", child_frame_id="base_link",
                         translation=Vector3(x=xyz[0], y=xyz[1], z=xyz[2]), rotation=_quat(*rpy))
    msg.timestamp.FromNanoseconds(ns(t))
    return msg.SerializeToString()


@given(st.lists(sample, min_size=1, max_size=6))
def test_reused_pose_and_transform_messages_are_the_bytes_of_fresh_ones(tmp_path_factory, samples):
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    with Recorder(path) as rec:
        for t, xyz, rpy in samples:  # zeros after non-zeros too: a field set back to 0 is unset
            rec.pose(TRUTH, t, "world", xyz, rpy)
            rec.pose(ESTIMATE, t, "world", xyz, rpy)
            rec.transform(t, "world", "base_link", xyz, rpy)
    with open(path, "rb") as f:
        got = [(c.topic, m.data) for _, c, m in make_reader(f).iter_messages(log_time_order=False)]
    want = []
    for t, xyz, rpy in samples:
        want += [(TRUTH, _fresh_pose(t, xyz, rpy)), (ESTIMATE, _fresh_pose(t, xyz, rpy)),
                 ("/tf", _fresh_tf(t, xyz, rpy))]
    assert got == want


ranges = st.lists(st.one_of(st.floats(0, 60), st.sampled_from([0.0, -0.0, float("inf")])),
                  max_size=40)


@given(st.lists(st.tuples(st.floats(0, 1e3), angle, angle, ranges), min_size=1, max_size=4))
def test_laser_scans_are_the_bytes_of_messages_built_whole(tmp_path_factory, scans):
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    with Recorder(path) as rec:
        for t, a0, a1, r in scans:
            rec.laser_scan("/lidar_h/scan", t, "lidar_h", a0, a1, np.array(r, dtype=float))
    with open(path, "rb") as f:
        got = [m.data for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    want = []
    for t, a0, a1, r in scans:
        msg = LaserScan(frame_id="lidar_h", start_angle=a0, end_angle=a1, ranges=r)
        msg.timestamp.FromNanoseconds(ns(t))
        msg.pose.orientation.w = 1.0
        want.append(msg.SerializeToString())
    assert got == want

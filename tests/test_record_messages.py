"""The recorder fills one pose and one transform message anew for every sample (the truth
sampler's rate), and appends a scan's ranges to the rest of its message packed: what it writes
must be the bytes of a message built afresh. Raw link bytes are schemaless and read back in the
order they were written across links; two recorders open at once keep their channels apart."""

from __future__ import annotations

import numpy as np
import pytest
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.LaserScan_pb2 import LaserScan
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from hypothesis import given
from hypothesis import strategies as st
from mcap.reader import make_reader

from harness.record import ESTIMATE, RAW_ENCODING, TRUTH, Recorder, _quat, ns, read_run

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


def test_raw_bytes_are_schemaless_and_read_back_in_written_order(tmp_path):
    # Same instants on several links: only the file's order tells what came first.
    written = [("lidar_h", "tx", 1.0, b"a"), ("mavlink", "tx", 1.0, b"b"), ("lidar_h", "rx", 1.0, b"c"),
               ("mavlink", "tx", 0.5, b"d"), ("lidar_h", "tx", 1.0, b"e")]
    with Recorder(tmp_path / "run.mcap", {"run": {"scenario": "x"}}) as rec:
        for link, direction, t, data in written:
            rec.raw(link, direction, t, data)
    back = read_run(tmp_path / "run.mcap")
    assert [(c.link, c.direction, c.t, c.data) for c in back.raw] == written
    assert back.metadata == {"run": {"scenario": "x"}}
    with open(tmp_path / "run.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert {c.message_encoding for c in summary.channels.values()} == {RAW_ENCODING}
    assert {c.schema_id for c in summary.channels.values()} == {0}


def test_two_recorders_at_once_keep_their_channels_apart(tmp_path):
    with Recorder(tmp_path / "a.mcap") as a, Recorder(tmp_path / "b.mcap") as b:
        a.raw("lidar_h", "tx", 0.0, b"to a")
        b.raw("lidar_h", "tx", 0.0, b"to b")
        a.pose(TRUTH, 1.0, "world", (1, 2, 3), (0, 0, 0))
    assert [c.data for c in read_run(tmp_path / "a.mcap").raw] == [b"to a"]
    assert [c.data for c in read_run(tmp_path / "b.mcap").raw] == [b"to b"]
    assert len(read_run(tmp_path / "a.mcap").poses[TRUTH]) == 1
    assert read_run(tmp_path / "b.mcap").poses[TRUTH] == []


def test_nothing_is_written_after_finish_and_finish_twice_is_harmless(tmp_path):
    rec = Recorder(tmp_path / "run.mcap")
    rec.raw("lidar_h", "tx", 0.0, b"kept")
    rec.finish()
    rec.raw("lidar_h", "tx", 1.0, b"dropped")
    rec.raw("mavlink", "rx", 1.0, b"dropped on a link not seen before")
    rec.pose(TRUTH, 1.0, "world", (1, 2, 3), (0, 0, 0))
    rec.finish()
    back = read_run(tmp_path / "run.mcap")
    assert [c.data for c in back.raw] == [b"kept"]
    assert back.poses[TRUTH] == []


def test_a_recording_that_cannot_be_written_names_its_path(tmp_path):
    path = tmp_path / "missing" / "run.mcap"
    with pytest.raises(FileNotFoundError, match=str(path)):
        Recorder(path)

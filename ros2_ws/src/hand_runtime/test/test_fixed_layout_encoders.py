"""The fixed-layout encoders write CDR that rclpy's own deserializer (the RMW's C type
support, which our code did not compute) decodes to the very message. Bytes are not
compared with rclpy's serializer: Fast CDR leaves alignment padding unset and pads the end
and empty sequences differently, all of which CDR allows."""

import numpy as np
import pytest
from geometry_msgs.msg import TransformStamped, WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState as JS

from hand_runtime.fixed_layout_encoders import (
    JointStateEncoder, TFMessageEncoder, WrenchStampedEncoder, encode_clock,
)


def assert_same_encoding(encoded: bytes, msg) -> None:
    assert deserialize_message(encoded, type(msg)) == msg
    assert deserialize_message(serialize_message(msg), type(msg)) == msg  # the oracle works


@pytest.mark.parametrize("names, frame, n", [
    ([f"joint_{i}" for i in range(23)], "", (23, 23, 23)),
    (["a", "bb", "ccc"], "forearm", (3, 0, 3)),   # empty velocity
    (["x"], "f", (1, 1, 0)),
    ([], "", (0, 0, 0)),
])
def test_bytes_equal_the_general_codec(names, frame, n):
    rng = np.random.default_rng(len(names))
    values = [rng.normal(size=k) for k in n]
    msg = JS(name=names, position=values[0].tolist(), velocity=values[1].tolist(),
             effort=values[2].tolist())
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1234, 567
    encoded = JointStateEncoder(names, frame).encode(1234, 567, *values)
    assert_same_encoding(encoded, msg)


@pytest.mark.parametrize("frame", ["index_tip", "", "abc", "abcdefgh"])
def test_wrench_bytes_equal_the_general_codec(frame):
    msg = WrenchStamped()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 99
    values = [0.5, -1.0, 2.25, 3.0, -0.125, 8.0]
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = values
    assert_same_encoding(WrenchStampedEncoder(frame).encode(7, 99, values), msg)


def test_clock_bytes_equal_the_general_codec():
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = 3, 4_000_000
    assert_same_encoding(encode_clock(3, 4_000_000), msg)


def test_tf_bytes_equal_the_general_codec():
    TFMessage = pytest.importorskip("tf2_msgs.msg").TFMessage  # built at make setup
    frames = [("world", "forearm"), ("forearm", "palm"), ("palm", "index_tip_x")]
    poses = np.random.default_rng(5).normal(size=(3, 7))
    ts = TransformStamped
    msg = TFMessage()
    for (parent, child), pose in zip(frames, poses):
        item = ts(child_frame_id=child)
        item.header.frame_id = parent
        item.header.stamp.sec, item.header.stamp.nanosec = 5, 6
        tr, rot = item.transform.translation, item.transform.rotation
        tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w = pose.tolist()
        msg.transforms.append(item)
    assert_same_encoding(TFMessageEncoder(frames).encode(5, 6, poses), msg)

import numpy as np
import pytest

from hand_runtime import messages
from hand_runtime.fixed_layout_encoders import (
    JointStateEncoder, TFMessageEncoder, WrenchStampedEncoder, encode_clock,
)

JS = messages.msg_type("sensor_msgs/msg/JointState")


@pytest.mark.parametrize("names, frame, n", [
    ([f"joint_{i}" for i in range(23)], "", (23, 23, 23)),
    (["a", "bb", "ccc"], "forearm", (3, 0, 3)),   # empty velocity
    (["x"], "f", (1, 1, 0)),
    ([], "", (0, 0, 0)),
])
def test_bytes_equal_the_general_codec(names, frame, n):
    rng = np.random.default_rng(len(names))
    values = [rng.normal(size=k) for k in n]
    msg = JS(name=names, position=values[0], velocity=values[1], effort=values[2])
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1234, 567
    encoded = JointStateEncoder(names, frame).encode(1234, 567, *values)
    assert encoded == messages.serialize(msg)
    assert messages.deserialize(encoded, "sensor_msgs/msg/JointState") == msg


@pytest.mark.parametrize("frame", ["index_tip", "", "abc", "abcdefgh"])
def test_wrench_bytes_equal_the_general_codec(frame):
    msg = messages.msg_type("geometry_msgs/msg/WrenchStamped")()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 99
    values = [0.5, -1.0, 2.25, 3.0, -0.125, 8.0]
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = values
    assert WrenchStampedEncoder(frame).encode(7, 99, values) == messages.serialize(msg)


def test_clock_bytes_equal_the_general_codec():
    msg = messages.msg_type("rosgraph_msgs/msg/Clock")()
    msg.clock.sec, msg.clock.nanosec = 3, 4_000_000
    assert encode_clock(3, 4_000_000) == messages.serialize(msg)


def test_tf_bytes_equal_the_general_codec():
    frames = [("world", "forearm"), ("forearm", "palm"), ("palm", "index_tip_x")]
    poses = np.random.default_rng(5).normal(size=(3, 7))
    ts = messages.msg_type("geometry_msgs/msg/TransformStamped")
    msg = messages.msg_type("tf2_msgs/msg/TFMessage")()
    for (parent, child), pose in zip(frames, poses):
        item = ts(child_frame_id=child)
        item.header.frame_id = parent
        item.header.stamp.sec, item.header.stamp.nanosec = 5, 6
        tr, rot = item.transform.translation, item.transform.rotation
        tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w = pose.tolist()
        msg.transforms.append(item)
    assert TFMessageEncoder(frames).encode(5, 6, poses) == messages.serialize(msg)

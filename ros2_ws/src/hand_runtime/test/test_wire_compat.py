"""hand_runtime on the wire is ROS 2 on the wire: checked against participants and
encoders that are not ours."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

import hand_runtime as rt
from hand_runtime import messages
from hand_runtime.testing import NodeProcess, spin_until

PEER = str(Path(__file__).with_name("plain_cyclone_peer.py"))

# Every message type the project puts on a topic or a service (the topic table of the top README).
PROJECT_TYPES = [
    "sensor_msgs/msg/JointState", "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo",
    "trajectory_msgs/msg/JointTrajectory", "geometry_msgs/msg/WrenchStamped",
    "std_msgs/msg/Bool", "visualization_msgs/msg/MarkerArray", "rosgraph_msgs/msg/Clock",
    "diagnostic_msgs/msg/DiagnosticArray", "tf2_msgs/msg/TFMessage",
]


def test_plain_cyclone_reader_receives_node_publication(rt_node):
    js = rt.msg_type("sensor_msgs/msg/JointState")
    pub = rt_node.create_publisher(js, "/hand/joint_states", 10)
    msg = js(name=["thumb_abd", "thumb_mcp"], position=[0.25, 1.0])
    msg.header.frame_id, msg.header.stamp.sec = "forearm", 12
    peer = subprocess.Popen([sys.executable, PEER, "listen"], stdout=subprocess.PIPE, text=True)
    assert spin_until(rt_node, lambda: (pub.publish(msg), peer.poll() is not None)[1], 25)
    got = json.loads(peer.stdout.read())
    assert got == {"name": ["thumb_abd", "thumb_mcp"], "position": [0.25, 1.0],
                   "frame_id": "forearm", "sec": 12}


def test_node_receives_plain_cyclone_publication(rt_node):
    got = []
    rt_node.create_subscription(rt.msg_type("sensor_msgs/msg/JointState"), "/hand/cmd",
                                got.append, 10)
    with NodeProcess([sys.executable, PEER, "talk"]):
        assert spin_until(rt_node, lambda: bool(got), 20)
    assert got[0].name == ["a", "b"] and list(got[0].position) == [0.5, -1.5]
    assert (got[0].header.stamp.sec, got[0].header.stamp.nanosec) == (7, 8)
    assert got[0].header.frame_id == "plain"


def test_plain_cyclone_client_gets_reply_from_node_service(rt_node):
    trigger = rt.srv_type("std_srvs/srv/Trigger")

    def reset(request, response):
        response.success, response.message = True, "reset done"
        return response

    rt_node.create_service(trigger, "/hand/sim/reset", reset)
    peer = subprocess.Popen([sys.executable, PEER, "call"], stdout=subprocess.PIPE, text=True)
    assert spin_until(rt_node, lambda: peer.poll() is not None, 25)
    reply = json.loads(peer.stdout.read())
    # The server copies the client's guid and sequence number into the reply header.
    assert reply == {"guid": 4242, "seq": 17, "success": True, "message": "reset done"}


@pytest.mark.parametrize("type_name", PROJECT_TYPES)
def test_bytes_equal_rosbags_serializer(type_name):
    """Fill a message with non-default values; our bytes must equal rosbags' bytes for a
    message built from rosbags' own classes, and decode back to an equal message."""
    ours = _filled(rt.msg_type(type_name), np.random.default_rng(0))
    data = messages.serialize(ours)
    store = get_typestore(Stores.ROS2_JAZZY)  # a fresh store, with rosbags' own classes
    theirs = _to_rosbags(ours, store)
    assert bytes(store.serialize_cdr(theirs, type_name)) == data
    assert messages.deserialize(data, type_name) == ours


def test_bytes_equal_cyclone_idl_encoder():
    """An independent encoder: Cyclone's own IDL machinery on the IdlStruct mirror."""
    from hand_runtime.dds.idl_mirror import mirror

    ours = _filled(rt.msg_type("sensor_msgs/msg/JointState"), np.random.default_rng(3))
    cyc = mirror("sensor_msgs/msg/JointState")
    header = mirror("std_msgs/msg/Header")(
        stamp=mirror("builtin_interfaces/msg/Time")(sec=ours.header.stamp.sec,
                                                     nanosec=ours.header.stamp.nanosec),
        frame_id=ours.header.frame_id)
    sample = cyc(header=header, name=list(ours.name), position=ours.position.tolist(),
                 velocity=ours.velocity.tolist(), effort=ours.effort.tolist())
    assert sample.serialize() == messages.serialize(ours)


def test_service_halves_are_one_zero_byte_when_empty():
    assert messages.serialize(rt.srv_type("std_srvs/srv/Trigger").Request()) == b"\0\1\0\0\0"
    assert messages.serialize(rt.srv_type("std_srvs/srv/Empty").Response()) == b"\0\1\0\0\0"


def _filled(cls, rng, depth=0):
    """An instance with every field set to a non-default value."""
    msg = cls()
    for name, desc in messages.registry().store.fielddefs[cls.__msgtype__][1]:
        setattr(msg, name, _value(desc, rng, depth))
    return msg


def _value(desc, rng, depth):
    from rosbags.typesys.base import Nodetype
    kind, rest = desc
    if kind == Nodetype.BASE:
        base = rest[0]
        if base == "string":
            return "s" + str(rng.integers(100))
        if base == "bool":
            return True
        # Quarters are exact in float32 too, so values survive a round trip unchanged.
        return rng.integers(-400, 400) / 4 if base.startswith("float") else int(rng.integers(1, 100))
    if kind == Nodetype.NAME:
        return _filled(rt.msg_type(rest), rng, depth + 1)
    inner, length = rest
    count = length if kind == Nodetype.ARRAY else (2 if depth < 3 else 0)
    return [_value(inner, rng, depth + 1) for _ in range(count)]


def _to_rosbags(msg, store):
    if isinstance(msg, messages.Message):
        cls = store.types[msg.__msgtype__]
        return cls(**{f: _to_rosbags(getattr(msg, f), store) for f in msg._fields})
    if isinstance(msg, list):
        return [_to_rosbags(v, store) for v in msg]
    return msg


def test_decoding_first_in_a_fresh_process_gives_our_nested_classes():
    """Decoding before any nested class was built must still give our classes."""
    data = messages.serialize(rt.msg_type("sensor_msgs/msg/JointState")(name=["a"]))
    code = ("import sys; from hand_runtime import messages as m; "
            f"msg = m.deserialize({data!r}, 'sensor_msgs/msg/JointState'); "
            "sys.exit(0 if isinstance(msg.header.stamp, m.Message) else 1)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0

"""Subscription callbacks that take (msg, msg_info) get rclpy's MessageInfo (Jazzy)."""

import time

import hand_runtime as rt
from hand_runtime.testing import spin_until


def test_two_argument_callbacks_get_source_and_receive_timestamps(rt_node):
    string = rt.msg_type("std_msgs/msg/String")
    got, plain = [], []
    rt_node.create_subscription(string, "/info_probe", lambda m, info: got.append((m, info)),
                                10, raw=True)
    rt_node.create_subscription(string, "/info_probe", plain.append, 10)
    pub = rt_node.create_publisher(string, "/info_probe", 10)
    assert spin_until(rt_node, lambda: pub.get_subscription_count() >= 2, 10)
    before = time.time_ns()
    pub.publish(string(data="x"))
    assert spin_until(rt_node, lambda: got and plain, 10)
    data, info = got[0]
    assert isinstance(data, bytes) and plain[0].data == "x"
    assert before <= info["source_timestamp"] <= info["received_timestamp"] <= time.time_ns()

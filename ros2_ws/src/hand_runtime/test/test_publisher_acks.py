"""Publisher.wait_for_all_acked (rclpy's API) on the DDS backend."""

import hand_runtime as rt
from hand_runtime.testing import spin_until, wait_for


def test_wait_for_all_acked_after_a_reliable_reader_got_the_sample(rt_node):
    if rt.BACKEND != "dds":
        return
    Bool = rt.msg_type("std_msgs/msg/Bool")
    qos = rt.QoSProfile(depth=10, reliability=rt.ReliabilityPolicy.RELIABLE)
    pub = rt_node.create_publisher(Bool, "/acks_test", qos)
    got = []
    other = rt.Node("acks_reader")
    other.create_subscription(Bool, "/acks_test", lambda m: got.append(m.data), qos)
    try:
        assert wait_for(lambda: pub.get_subscription_count() == 1, 10)
        pub.publish(Bool(data=True))
        assert pub.wait_for_all_acked(rt.Duration(seconds=5.0)) is True
        assert spin_until(other, lambda: got == [True], 5)
    finally:
        other.destroy_node()

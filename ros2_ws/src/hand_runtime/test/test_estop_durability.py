"""An estop subscriber hears volatile publishers (`hand topic pub`) and latched ones."""

import time

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool

from hand_runtime.estop import LATCHED, subscribe_any_durability

VOLATILE = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)


def spin_until(executor, predicate, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not predicate():
        executor.spin_once(0.02)
    return predicate()


def test_volatile_publisher_reaches_it_where_a_latched_only_reader_hears_nothing(rt_node):
    heard, latched_only = [], []
    listener = Node("estop_listener")
    subscribe_any_durability(listener, Bool, "/hand/estop", lambda m: heard.append(m.data))
    # DDS never matches a transient-local reader with a volatile writer: the defect this fixes
    listener.create_subscription(Bool, "/hand/estop", lambda m: latched_only.append(m.data),
                                 LATCHED)
    pub = rt_node.create_publisher(Bool, "/hand/estop", VOLATILE)
    executor = SingleThreadedExecutor()
    executor.add_node(rt_node)
    executor.add_node(listener)
    assert spin_until(executor, lambda: pub.get_subscription_count() >= 1, 10)
    pub.publish(Bool(data=True))
    assert spin_until(executor, lambda: heard == [True], 5), heard
    spin_until(executor, lambda: False, 0.3)
    assert latched_only == []
    listener.destroy_node()


def test_latched_estop_reaches_a_late_joiner(rt_node):
    pub = rt_node.create_publisher(Bool, "/hand/estop", LATCHED)
    pub.publish(Bool(data=True))
    heard = []
    late = Node("estop_late_joiner")
    subscribe_any_durability(late, Bool, "/hand/estop", lambda m: heard.append(m.data))
    executor = SingleThreadedExecutor()
    executor.add_node(rt_node)
    executor.add_node(late)
    assert spin_until(executor, lambda: True in heard, 10), heard
    late.destroy_node()

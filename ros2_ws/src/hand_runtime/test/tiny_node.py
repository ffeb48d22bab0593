"""A minimal node on run_node for the entry-point tests: publishes and takes JointStates at
1 kHz (so a signal lands inside rclpy's take and publish calls), with one int parameter."""

import sys

from rclpy.node import Node
from sensor_msgs.msg import JointState

from hand_runtime import ParameterSpec, declare_parameters, run_node


class Tiny(Node):
    PARAMETERS = [ParameterSpec("count", 3, "an int parameter")]

    def __init__(self) -> None:
        super().__init__("tiny", namespace="/hand")
        self.p = declare_parameters(self, self.PARAMETERS)
        pub = self.create_publisher(JointState, "tiny_states", 10)
        self.create_subscription(JointState, "tiny_states", lambda m: None, 10)
        msg = JointState(name=[f"j{i}" for i in range(23)], position=[0.0] * 23)
        self.create_timer(0.001, lambda: pub.publish(msg))
        self.get_logger().info("tiny is up")


if __name__ == "__main__":
    sys.exit(run_node(Tiny, executable="tiny_node", description="a tiny test node"))

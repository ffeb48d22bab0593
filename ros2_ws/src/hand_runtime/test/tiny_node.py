"""A minimal node on run_node for the entry-point tests: publishes and takes JointStates at
1 kHz (so a signal lands inside rclpy's take and publish calls), with one int parameter;
build_topics:=N makes its __init__ subscribe to N topics and look up their publishers
first, as the recorder's does (so a signal lands while the node is being built)."""

import sys

from rclpy.node import Node
from sensor_msgs.msg import JointState

from hand_runtime import ParameterSpec, declare_parameters, run_node


class Tiny(Node):
    PARAMETERS = [ParameterSpec("count", 3, "an int parameter"),
                  ParameterSpec("build_topics", 0, "topics to subscribe to in __init__")]

    def __init__(self) -> None:
        super().__init__("tiny", namespace="/hand")
        self.p = declare_parameters(self, self.PARAMETERS)
        if self.p["build_topics"]:
            self.get_logger().info("tiny is building")
        for i in range(self.p["build_topics"]):
            self.get_publishers_info_by_topic(f"/hand/build_{i}")
            self.create_subscription(JointState, f"build_{i}", lambda m: None, 10)
        pub = self.create_publisher(JointState, "tiny_states", 10)
        self.create_subscription(JointState, "tiny_states", lambda m: None, 10)
        msg = JointState(name=[f"j{i}" for i in range(23)], position=[0.0] * 23)
        self.create_timer(0.001, lambda: pub.publish(msg))
        self.get_logger().info("tiny is up")


if __name__ == "__main__":
    sys.exit(run_node(Tiny, executable="tiny_node", description="a tiny test node"))

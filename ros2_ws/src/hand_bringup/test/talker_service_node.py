"""Test node: publishes JointState at 50 Hz on /hand/joint_states, serves /hand/sim/reset
(Trigger) and /hand/sim/pause (SetBool), and logs each std_msgs/String it gets on
/hand/talker/say as `heard: <data>` (so a test sees what a publisher reached it with)."""

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from hand_runtime import ParameterSpec, declare_parameters, run_node


class TalkerService(Node):
    PARAMETERS = (ParameterSpec("gain", 1.5, "a double to get and set", read_only=False),
                  ParameterSpec("limits.low", -1, "a nested integer (dumped as limits: {low})"))

    def __init__(self) -> None:
        super().__init__("talker_service")
        declare_parameters(self, self.PARAMETERS)
        self.pub = self.create_publisher(JointState, "/hand/joint_states", 10)
        self.msg = JointState(name=["index_mcp", "index_pip"], position=[0.5, 0.25])
        self.create_timer(0.02, lambda: self.pub.publish(self.msg))
        self.paused = False
        self.create_service(Trigger, "/hand/sim/reset", self.reset)
        self.create_service(SetBool, "/hand/sim/pause", self.pause)
        self.create_subscription(String, "/hand/talker/say",
                                 lambda m: self.get_logger().info(f"heard: {m.data}"), 10)

    def reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = True, "reset to initial state"
        return response

    def pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.paused = request.data
        response.success, response.message = True, f"paused={self.paused}"
        return response


if __name__ == "__main__":
    raise SystemExit(run_node(TalkerService, executable="talker_service", description=__doc__))

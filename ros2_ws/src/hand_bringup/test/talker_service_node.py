"""Test node: publishes JointState at 50 Hz on /hand/joint_states and serves
/hand/sim/reset (Trigger) and /hand/sim/pause (SetBool)."""

import hand_runtime as rt


class TalkerService(rt.Node):
    def __init__(self) -> None:
        super().__init__("talker_service")
        js = rt.msg_type("sensor_msgs/msg/JointState")
        self.pub = self.create_publisher(js, "/hand/joint_states", 10)
        self.msg = js(name=["index_mcp", "index_pip"], position=[0.5, 0.25])
        self.create_timer(0.02, lambda: self.pub.publish(self.msg))
        self.paused = False
        self.create_service(rt.srv_type("std_srvs/srv/Trigger"), "/hand/sim/reset", self.reset)
        self.create_service(rt.srv_type("std_srvs/srv/SetBool"), "/hand/sim/pause", self.pause)

    def reset(self, request, response):
        response.success, response.message = True, "reset to initial state"
        return response

    def pause(self, request, response):
        self.paused = request.data
        response.success, response.message = True, f"paused={self.paused}"
        return response


if __name__ == "__main__":
    raise SystemExit(rt.run_node(TalkerService, executable="talker_service",
                                 description=__doc__))

"""A test node in its own process: echoes JointState, Image and JointTrajectory.

Each message on `in/<kind>` is republished on `out/<kind>`; names are relative, so
namespaces and remaps given on the command line decide where they end up.
"""

import hand_runtime as rt

KINDS = {
    "joint_states": "sensor_msgs/msg/JointState",
    "image": "sensor_msgs/msg/Image",
    "trajectory": "trajectory_msgs/msg/JointTrajectory",
}


class Relay(rt.Node):
    PARAMETERS = [
        rt.ParameterSpec("gain", 1.0, "multiplies JointState positions"),
        rt.ParameterSpec("label", "none", "written into header.frame_id"),
    ]

    def __init__(self) -> None:
        super().__init__("relay")
        self.params = rt.declare_parameters(self, self.PARAMETERS)
        for kind, type_name in KINDS.items():
            cls = rt.msg_type(type_name)
            pub = self.create_publisher(cls, f"out/{kind}", 10)
            self.create_subscription(cls, f"in/{kind}", self._relay(kind, pub), 10)

    def _relay(self, kind, pub):
        def callback(msg):
            if kind == "joint_states":
                msg.position = msg.position * self.params["gain"]
            msg.header.frame_id = self.params["label"]
            pub.publish(msg)
        return callback


def main() -> int:
    return rt.run_node(Relay, executable="relay_node", description=__doc__)


if __name__ == "__main__":
    raise SystemExit(main())

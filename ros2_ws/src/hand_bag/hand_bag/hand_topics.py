"""The hand's topics (the design's topic table), which the recorder subscribes to before
any publisher is seen. Plain data, no middleware.

A one-shot publisher (`hand grasp`, `ros2 topic pub --once /hand/joint_targets ...`) is
gone before discovery (every `discovery_period`) could find its topic; a subscription
made at start is matched as soon as the publisher appears, so its message is recorded.
Relative names resolve in the recorder's namespace (`/hand` by default), so a recorder in
`/left_hand` subscribes to that hand's topics.
"""

from __future__ import annotations

FINGERS = ("thumb", "index", "middle", "ring", "little")
JOINT_STATE = "sensor_msgs/msg/JointState"

# name -> (type, latched): latched topics are published reliable + transient local.
KNOWN_TOPICS: dict[str, tuple[str, bool]] = {
    "joint_states": (JOINT_STATE, False),
    "tendon_forces": (JOINT_STATE, False),
    "actuator_states": (JOINT_STATE, False),
    "actuator_commands": (JOINT_STATE, False),
    "joint_targets": ("trajectory_msgs/msg/JointTrajectory", False),
    "estop": ("std_msgs/msg/Bool", True),
    "robot_description": ("std_msgs/msg/String", True),
    "capture/human_joint_states": (JOINT_STATE, False),
    "capture/markers": ("visualization_msgs/msg/MarkerArray", False),
    **{f"{finger}/tip_wrench": ("geometry_msgs/msg/WrenchStamped", False)
       for finger in FINGERS},
    "/camera/rgb/image_raw": ("sensor_msgs/msg/Image", False),
    "/camera/depth_registered/image_raw": ("sensor_msgs/msg/Image", False),
    "/camera/rgb/camera_info": ("sensor_msgs/msg/CameraInfo", False),
    "/tf": ("tf2_msgs/msg/TFMessage", False),
    "/tf_static": ("tf2_msgs/msg/TFMessage", True),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", False),
    "/clock": ("rosgraph_msgs/msg/Clock", False),
}

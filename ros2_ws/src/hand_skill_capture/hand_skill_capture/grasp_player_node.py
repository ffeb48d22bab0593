"""Plays a recorded grasp (from `hand-capture save`) onto joint_targets: teleoperation by
recorded skill. One trajectory_msgs/JointTrajectory point per period, following the
recording's timing; targets are clamped to the robot's joint limits (hand_description).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hand_description import load_hand
from hand_runtime import ParameterSpec, declare_parameters, run_node
from hand_skill_capture.grasp_library import GraspRecording, grasp_path


class GraspPlayerNode(Node):
    PARAMETERS = [
        ParameterSpec("grasp", "cylindrical", "recorded grasp: a name in the library "
                      "($HAND_GRASP_LIBRARY or ~/.local/share/hand_skill_capture/grasps) "
                      "or a .yaml path"),
        ParameterSpec("library", "", "grasp library directory (empty: the default)"),
        ParameterSpec("rate", 30.0, "targets per second, Hz"),
        ParameterSpec("loop", False, "replay from the start when done (false: hold the "
                      "last posture)"),
        ParameterSpec("robot", "pupin", "hand preset whose joint limits clamp the targets"),
    ]

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("namespace", "/hand")
        super().__init__("grasp_player", **kwargs)
        self.p = declare_parameters(self, self.PARAMETERS)
        if not 0 < self.p["rate"] <= 1000:
            raise ValueError(f"parameter rate must be within (0, 1000] Hz, got {self.p['rate']}")
        self.grasp = GraspRecording.load(grasp_path(self.p["grasp"], self.p["library"] or None))
        robot = load_hand(self.p["robot"])
        missing = sorted(set(self.grasp.robot_joints) - set(robot.joint_names))
        if missing:
            raise ValueError(f"grasp '{self.grasp.name}' names joints {robot.name!r} lacks: "
                             f"{missing}")
        idx = [robot.joint_names.index(n) for n in self.grasp.robot_joints]
        self.lower, self.upper = robot.joint_limits[idx].T
        self.pub = self.create_publisher(JointTrajectory, "joint_targets", 10)
        self._t0: float | None = None
        self.create_timer(1.0 / self.p["rate"], self._tick)
        self.get_logger().info(f"playing '{self.grasp.name}' ({self.grasp.duration:.2f} s, "
                               f"{len(self.grasp.times)} samples) on joint_targets")

    def _tick(self) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        if self._t0 is None:
            self._t0 = now
        t = now - self._t0
        if self.p["loop"] and self.grasp.duration > 0:
            t %= self.grasp.duration + 1.0 / self.p["rate"]
        q = np.clip(self.grasp.robot_at(t), self.lower, self.upper)
        msg = JointTrajectory()
        # header.stamp stays 0, "start on arrival", as the capture node's targets: a stamp is
        # a trajectory's start time, and this node's clock need not be the controller's
        # (wall time against a controller on the simulator's /clock would wait decades)
        msg.joint_names = list(self.grasp.robot_joints)
        point = JointTrajectoryPoint()
        point.positions = q.tolist()
        msg.points = [point]
        self.pub.publish(msg)


def main(argv: list[str] | None = None) -> int:
    return run_node(GraspPlayerNode, executable="grasp_player_node", description=__doc__,
                       argv=argv)


if __name__ == "__main__":
    raise SystemExit(main())

"""Setpoints for `<ns>/joint_targets` and the topic names under a hand's namespace: shared by
`hand grasp` and `hand teleop`. (estop's QoS is hand_runtime.estop.LATCHED.)"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from builtin_interfaces.msg import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hand_bringup.cli_node import in_namespace

# Reliable, volatile, depth 10: every setpoint arrives, none replays to late joiners.
TARGETS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)


def topic(ns: str, name: str) -> str:
    """`<ns>/<name>` for a namespace like ``/hand`` (rcl rules); ValueError if malformed."""
    return in_namespace(ns, name)


def trajectory(joint_names: Sequence[str], positions: Sequence[float],
               efforts: Sequence[float] | None, duration: float) -> Any:
    """A JointTrajectory with one point reached `duration` seconds from now."""
    if not (math.isfinite(duration) and duration >= 0):
        raise ValueError(f"duration must be a finite number of seconds >= 0, got {duration}")
    sec = int(math.floor(duration))
    nanosec = min(int(round((duration - sec) * 1e9)), 999_999_999)
    point = JointTrajectoryPoint(
        positions=[float(p) for p in positions],
        effort=[float(e) for e in efforts] if efforts is not None else [],
        time_from_start=Duration(sec=sec, nanosec=nanosec))
    # stamp 0: "start now" (trajectory_msgs convention), so no clock is needed here
    return JointTrajectory(joint_names=list(joint_names), points=[point])

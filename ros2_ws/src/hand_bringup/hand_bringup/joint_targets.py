"""Sending setpoints on `<ns>/joint_targets` and estop on `<ns>/estop`: shared by grasp and teleop."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import hand_runtime as rt
from hand_runtime import names

TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
BOOL = "std_msgs/msg/Bool"


def topic(ns: str, name: str) -> str:
    """`<ns>/<name>` for a namespace like ``/hand`` (rcl rules); ValueError if malformed."""
    return names.expand_topic_name(name, "hand", names.normalize_namespace(ns))


def targets_qos() -> Any:
    """Reliable, volatile, depth 10: every setpoint arrives, none replays to late joiners."""
    return rt.QoSProfile(depth=10, reliability=rt.ReliabilityPolicy.RELIABLE,
                         durability=rt.DurabilityPolicy.VOLATILE)


def estop_qos() -> Any:
    """estop is published reliable + transient local, so a late joiner sees the last one."""
    return rt.QoSProfile(depth=1, reliability=rt.ReliabilityPolicy.RELIABLE,
                         durability=rt.DurabilityPolicy.TRANSIENT_LOCAL)


def trajectory(joint_names: Sequence[str], positions: Sequence[float],
               efforts: Sequence[float] | None, duration: float) -> Any:
    """A JointTrajectory with one point reached `duration` seconds from now."""
    if not (math.isfinite(duration) and duration >= 0):
        raise ValueError(f"duration must be a finite number of seconds >= 0, got {duration}")
    msg_cls = rt.msg_type(TRAJECTORY)
    point_cls = rt.msg_type("trajectory_msgs/msg/JointTrajectoryPoint")
    duration_cls = rt.msg_type("builtin_interfaces/msg/Duration")
    sec = int(math.floor(duration))
    nanosec = min(int(round((duration - sec) * 1e9)), 999_999_999)
    point = point_cls(positions=[float(p) for p in positions],
                      effort=[float(e) for e in efforts] if efforts is not None else [],
                      time_from_start=duration_cls(sec=sec, nanosec=nanosec))
    # stamp 0: "start now" (trajectory_msgs convention), so no clock is needed here
    return msg_cls(joint_names=list(joint_names), points=[point])

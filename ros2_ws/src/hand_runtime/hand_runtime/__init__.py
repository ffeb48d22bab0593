"""hand_runtime: write a node once against rclpy's API; run it on rclpy or on Cyclone DDS.

    import hand_runtime as rt
    JointState = rt.msg_type("sensor_msgs/msg/JointState")
    rt.init()
    node = rt.Node("talker")
    pub = node.create_publisher(JointState, "/hand/joint_states", 10)

The backend is real rclpy when it can be imported (or HAND_RMW=rclpy), otherwise the
Cyclone DDS backend (HAND_RMW=dds), which speaks rmw_cyclonedds' wire conventions.
"""

from __future__ import annotations

import importlib
from typing import Any

from hand_runtime.backend import BACKEND
from hand_runtime.node_main import ParameterSpec, declare_parameters, run_node

if BACKEND == "rclpy":  # pragma: no cover - needs a ROS 2 install
    from rclpy import init, ok, shutdown, spin, spin_once, spin_until_future_complete, try_shutdown
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import (
        DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
        qos_profile_sensor_data, qos_profile_system_default,
    )
    from rclpy.parameter import Parameter
    from rclpy.clock import Clock, ClockType
    from rclpy.duration import Duration
    from rclpy.time import Time

    qos_profile_latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
else:
    from hand_runtime.clock import Clock, ClockType, Duration, Time
    from hand_runtime.dds import (
        Node, SingleThreadedExecutor, init, ok, shutdown, spin, spin_once,
        spin_until_future_complete, try_shutdown,
    )
    from hand_runtime.parameters import Parameter
    from hand_runtime.qos import (
        DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
        qos_profile_latched, qos_profile_sensor_data, qos_profile_system_default,
    )


def steady_clock() -> Any:
    """A STEADY_TIME clock: for timers that must run whatever use_sim_time says (the sim
    steps on it, since it publishes the /clock that sim-time timers wait for)."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def msg_type(name: str) -> Any:
    """The message class for `pkg/msg/Name`: rclpy's generated class, or ours."""
    from hand_runtime import messages
    full = messages.normalize_type_name(name)
    if BACKEND == "rclpy":  # pragma: no cover
        return _generated(full, "message")
    return messages.msg_type(full)


def srv_type(name: str) -> Any:
    """The service type for `pkg/srv/Name` (with .Request and .Response)."""
    from hand_runtime import messages
    full = messages.normalize_type_name(name, "srv")
    if BACKEND == "rclpy":  # pragma: no cover
        return _generated(full, "service")
    return messages.srv_type(full)


def _generated(full: str, what: str) -> Any:  # pragma: no cover - rclpy only
    """rclpy's generated class for `pkg/kind/Name`; an unknown one is the same
    MessageError as on the dds backend, not an ImportError from deep inside."""
    from hand_runtime.messages import MessageError
    pkg, kind, cls = full.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)
    except (ImportError, AttributeError):
        raise MessageError(f"unknown {what} type '{full}'") from None


__all__ = [
    "BACKEND", "Clock", "ClockType", "Duration", "DurabilityPolicy", "HistoryPolicy", "Node", "Parameter",
    "ParameterSpec", "QoSProfile", "ReliabilityPolicy", "SingleThreadedExecutor", "Time",
    "declare_parameters", "init", "msg_type", "ok", "qos_profile_latched",
    "qos_profile_sensor_data", "qos_profile_system_default", "run_node", "shutdown", "spin",
    "spin_once", "spin_until_future_complete", "srv_type", "steady_clock", "try_shutdown",
]

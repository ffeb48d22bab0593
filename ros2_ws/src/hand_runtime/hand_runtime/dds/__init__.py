"""The Cyclone DDS backend: rclpy's API on the ROS 2 wire conventions."""

from hand_runtime.dds.context import Context, default_context, init, ok, shutdown, try_shutdown
from hand_runtime.dds.executor import (
    SingleThreadedExecutor, spin, spin_once, spin_until_future_complete,
)
from hand_runtime.dds.node import Node

__all__ = [
    "Context", "Node", "SingleThreadedExecutor", "default_context", "init", "ok", "shutdown",
    "spin", "spin_once", "spin_until_future_complete", "try_shutdown",
]

"""ROS type names (`pkg/msg/Name`) to the generated rclpy classes, for tools that take a
type on the command line or from a bag (rosidl_runtime_py's utilities are not on PyPI)."""

from __future__ import annotations

import importlib
from typing import Any


class MessageError(ValueError):
    """A type name, message text or message value that cannot be used."""


def normalize_type_name(name: str, kind: str = "msg") -> str:
    """`pkg/Name` -> `pkg/<kind>/Name`; `pkg/msg/Name` is returned as it is."""
    parts = name.strip().split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/{kind}/{parts[1]}"
    if len(parts) == 3 and all(parts):
        return name.strip()
    raise MessageError(f"'{name}' is not a type name of the form pkg/{kind}/Name")


def _generated(name: str, kind: str) -> Any:
    full = normalize_type_name(name, kind)
    pkg, got_kind, cls = full.split("/")
    what = {"msg": "message", "srv": "service", "action": "action"}[kind]
    if got_kind != kind:
        raise MessageError(f"'{full}' is not a {what} type (pkg/{kind}/Name)")
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), cls)
    except (ImportError, AttributeError):
        raise MessageError(f"unknown {what} type '{full}'") from None


def msg_type(name: str) -> Any:
    """The generated message class for `pkg/msg/Name` (or `pkg/Name`)."""
    return _generated(name, "msg")


def srv_type(name: str) -> Any:
    """The generated service class for `pkg/srv/Name` (with .Request and .Response)."""
    return _generated(name, "srv")


def action_type(name: str) -> Any:
    """The generated action class for `pkg/action/Name`."""
    return _generated(name, "action")


def type_name_of(cls_or_msg: Any) -> str:
    """The ROS type name of a generated class or message (`sensor_msgs/msg/JointState`)."""
    cls = cls_or_msg if isinstance(cls_or_msg, type) else type(cls_or_msg)
    module = cls.__module__.split(".")  # sensor_msgs.msg._joint_state
    return f"{module[0]}/{module[1]}/{cls.__name__}"

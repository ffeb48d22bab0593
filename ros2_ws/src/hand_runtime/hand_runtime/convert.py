"""The one conversion between the backend's message objects and ours, through CDR bytes.

On the DDS backend the backend's classes are ours and nothing is converted. On rclpy,
rclpy's generated classes and ours meet at the bytes both put on the wire (rclpy's
serialize_message and our rosbags codec), so every field and type converts exactly. The
tools (YAML, CSV, service requests) work on our classes and convert at the edge.
"""

from __future__ import annotations

from typing import Any

from hand_runtime import messages
from hand_runtime.backend import BACKEND


def to_ours(msg: Any) -> messages.Message:
    """Our message for a backend message (or CDR bytes of a known type, see from_cdr)."""
    if isinstance(msg, messages.Message):
        return msg
    from rclpy.serialization import serialize_message  # pragma: no cover - needs ROS 2

    return messages.deserialize(serialize_message(msg), messages.type_name_of(msg))


def to_backend(msg: messages.Message, backend_cls: Any) -> Any:
    """The backend's message of class `backend_cls` for our message `msg`."""
    if BACKEND == "dds" or isinstance(msg, backend_cls):
        return msg
    from rclpy.serialization import deserialize_message  # pragma: no cover - needs ROS 2

    return deserialize_message(messages.serialize(msg), backend_cls)


def from_cdr(data: bytes | memoryview, type_name: str) -> messages.Message:
    """Our message from the CDR bytes of a raw subscription (either backend)."""
    return messages.deserialize(bytes(data), messages.normalize_type_name(type_name))


def call(node: Any, client: Any, request: messages.Message, timeout_sec: float) -> Any:
    """Call a service and spin `node` until the reply (ours) or the timeout (None).
    rclpy's Client.call() waits on an event only a spinning executor sets; this works
    alike on both backends."""
    import hand_runtime

    future = client.call_async(to_backend(request, client.srv_type.Request))
    hand_runtime.spin_until_future_complete(node, future, timeout_sec=timeout_sec)
    if not future.done() or future.result() is None:
        return None
    return to_ours(future.result())

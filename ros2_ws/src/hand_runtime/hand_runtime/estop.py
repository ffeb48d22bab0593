"""Subscribing to a safety topic such as `estop` so that every publisher reaches it.

`/hand/estop` is published reliable + transient local, so a node that starts late still
learns that the hand is stopped. But DDS never matches a transient-local reader with a
volatile writer, and volatile is what `ros2 topic pub` and `hand topic pub` use unless
told otherwise: a latched-only subscriber would silently miss an operator's estop.
Two readers, one of each durability, hear both kinds of publisher (a latched writer
feeds both; the callback is idempotent for a Bool state, so the repeat is harmless).
"""

from __future__ import annotations

from typing import Any, Callable

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# What a latched safety topic is published with: late joiners get the last state.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def subscribe_any_durability(node: Any, msg_type: Any, topic: str,
                             callback: Callable[[Any], None]) -> list[Any]:
    """Reliable subscriptions to `topic` that match latched and volatile publishers."""
    return [node.create_subscription(msg_type, topic, callback, QoSProfile(
                depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=durability))
            for durability in (DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE)]

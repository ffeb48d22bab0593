"""What the node shells need from rclpy for a bag: the generated class of a recorded type
(service event types included) and QoS profiles to and from the bag's plain dicts."""

from __future__ import annotations

from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hand_bag import qos_profiles, schemas
from hand_runtime.type_names import MessageError, msg_type, srv_type


def message_class(type_name: str) -> Any:
    """The generated class for a bag's type: `pkg/msg/Name`, or `pkg/srv/Name_Event` (a
    service event topic's type). MessageError when it is not installed here."""
    service = schemas.service_of_event(type_name)
    if service is None:
        return msg_type(type_name)
    event = getattr(srv_type(service), "Event", None)
    if event is None:  # a service generated before service events existed (pre-Iron)
        raise MessageError(f"service type '{service}' has no event type here")
    return event


def to_rclpy(profile: dict[str, Any]) -> QoSProfile:
    """A bag's QoS dict as an rclpy QoSProfile (keep last)."""
    return QoSProfile(
        depth=max(int(profile["depth"]), 1),
        history=HistoryPolicy.KEEP_LAST,
        reliability=(ReliabilityPolicy.BEST_EFFORT if profile["reliability"] == "best_effort"
                     else ReliabilityPolicy.RELIABLE),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL
                    if profile["durability"] == "transient_local"
                    else DurabilityPolicy.VOLATILE))


def from_rclpy(profile: QoSProfile) -> dict[str, Any]:
    """An rclpy QoSProfile (a discovered publisher's) as the dict the bag stores."""
    def name(policy: Any) -> str:
        return getattr(policy, "name", str(policy)).lower()
    return qos_profiles.profile(name(profile.reliability), name(profile.durability),
                                name(profile.history), int(profile.depth))


__all__ = ["MessageError", "from_rclpy", "message_class", "to_rclpy"]

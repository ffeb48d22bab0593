"""QoS profiles in rclpy's vocabulary, shared by the DDS backend and the tools."""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace


class ReliabilityPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    RELIABLE = 1
    BEST_EFFORT = 2


class DurabilityPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    TRANSIENT_LOCAL = 1
    VOLATILE = 2


class HistoryPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    KEEP_LAST = 1
    KEEP_ALL = 2


@dataclass(frozen=True)
class QoSProfile:
    """The subset of rclpy.qos.QoSProfile that the nodes and tools use."""

    depth: int = 10
    reliability: ReliabilityPolicy = ReliabilityPolicy.RELIABLE
    durability: DurabilityPolicy = DurabilityPolicy.VOLATILE
    history: HistoryPolicy = HistoryPolicy.KEEP_LAST

    def with_depth(self, depth: int) -> "QoSProfile":
        return replace(self, depth=depth)


# The profiles of rmw/qos_profiles.h that rclpy exposes.
qos_profile_system_default = QoSProfile()
qos_profile_sensor_data = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
qos_profile_services_default = QoSProfile()
qos_profile_parameters = QoSProfile(depth=1000)
# Latched topics such as /hand/estop and /tf_static: late joiners get the last value.
qos_profile_latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def as_profile(qos: "QoSProfile | int") -> QoSProfile:
    """rclpy accepts a depth in place of a profile; so do we."""
    if isinstance(qos, int):
        if qos < 0:
            raise ValueError(f"QoS depth must be >= 0, got {qos}")
        return QoSProfile(depth=qos)
    if not isinstance(qos, QoSProfile):
        raise TypeError(f"expected a QoSProfile or a history depth, got {type(qos).__name__}")
    return qos

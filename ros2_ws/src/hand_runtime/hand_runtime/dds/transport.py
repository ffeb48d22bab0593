"""Raw-CDR readers and writers on Cyclone DDS.

Payloads are encoded by rosbags (`hand_runtime.messages`), so we hand Cyclone bytes
through its C layer instead of letting it re-encode with its Python IDL machinery;
the IdlStruct mirror only names and describes the type for discovery.
"""

from __future__ import annotations

from typing import Any

from cyclonedds._clayer import ddspy_take, ddspy_write
from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from hand_runtime.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

DDS_INFINITY = 0x7FFF_FFFF_FFFF_FFFF  # dds_duration_t DDS_INFINITY
_ANY = SampleState.Any | ViewState.Any | InstanceState.Any


def dds_qos(profile: QoSProfile, user_data: bytes | None = None) -> Qos:
    """rclpy QoS -> Cyclone QoS, as rmw_cyclonedds' create_readwrite_qos() maps it."""
    policies = []
    if profile.reliability == ReliabilityPolicy.BEST_EFFORT:
        policies.append(Policy.Reliability.BestEffort)
    else:
        # rmw_cyclonedds: reliable writers block without limit when their history is full.
        policies.append(Policy.Reliability.Reliable(max_blocking_time=DDS_INFINITY))
    if profile.history == HistoryPolicy.KEEP_ALL:
        history = Policy.History.KeepAll
    else:
        history = Policy.History.KeepLast(max(1, profile.depth))
    policies.append(history)
    if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL:
        policies.append(Policy.Durability.TransientLocal)
        # rmw_cyclonedds keeps the durability service history equal to the QoS history,
        # so a late joiner gets up to `depth` samples (Cyclone's default keeps 1).
        policies.append(Policy.DurabilityService(
            cleanup_delay=0, history=history, max_samples=-1, max_instances=-1,
            max_samples_per_instance=-1))
    else:
        policies.append(Policy.Durability.Volatile)
    if user_data:
        policies.append(Policy.Userdata(user_data))
    return Qos(*policies)


def delete_entity(entity: Any) -> None:
    """Delete a Cyclone entity now (the Python binding otherwise waits for GC)."""
    ref = getattr(entity, "_ref", None)
    if ref is not None and ref in entity._entities:
        del entity._entities[ref]
        entity._delete(ref)


class TopicCache:
    """One Cyclone Topic per (name, type) in a participant; Cyclone forbids duplicates."""

    def __init__(self, participant: Any) -> None:
        self._participant = participant
        self._topics: dict[tuple[str, str], Topic] = {}

    def get(self, name: str, idl_type: type) -> Topic:
        key = (name, idl_type.__idl_typename__ if hasattr(idl_type, "__idl_typename__")
               else idl_type.__name__)
        if key not in self._topics:
            self._topics[key] = Topic(self._participant, name, idl_type)
        return self._topics[key]


class RawWriter:
    def __init__(self, participant: Any, topic: Topic, qos: Qos) -> None:
        self.writer = DataWriter(participant, topic, qos=qos)

    def write(self, data: bytes) -> None:
        ret = ddspy_write(self.writer._ref, data)
        if ret < 0:
            raise RuntimeError(f"DDS write failed on '{self.writer.topic.name}' (code {ret})")

    @property
    def guid(self) -> bytes:
        return self.writer.guid.bytes

    @property
    def instance_handle(self) -> int:
        return self.writer.get_instance_handle()

    def matched_count(self) -> int:
        return len(self.writer.get_matched_subscriptions())

    def wait_for_acks(self, timeout_ns: int) -> bool:
        """True once every matched reliable reader acknowledged all data written."""
        return bool(self.writer.wait_for_acks(max(0, int(timeout_ns))))

    def close(self) -> None:
        delete_entity(self.writer)


class RawReader:
    def __init__(self, participant: Any, topic: Topic, qos: Qos) -> None:
        self.reader = DataReader(participant, topic, qos=qos)
        self.condition = ReadCondition(self.reader, _ANY)

    def take(self, limit: int = 64) -> list[tuple[bytes, Any]]:
        """Up to `limit` (payload, sample info) pairs; invalid samples are skipped."""
        if not self.condition._triggered(self.condition._ref):
            return []  # a cheap C check; a take that finds nothing costs far more
        ret = ddspy_take(self.reader._ref, _ANY, limit)
        if isinstance(ret, int):
            raise RuntimeError(f"DDS take failed on '{self.reader.topic.name}' (code {ret})")
        return [(data, info) for data, info in ret if info.valid_data]

    @property
    def guid(self) -> bytes:
        return self.reader.guid.bytes

    def matched_count(self) -> int:
        return len(self.reader.get_matched_publications())

    def close(self) -> None:
        delete_entity(self.condition)
        delete_entity(self.reader)

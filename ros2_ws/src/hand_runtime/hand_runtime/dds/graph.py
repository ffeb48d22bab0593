"""What DDS discovery knows: ROS topics, services and their types (`ros2 topic list -t`)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, \
    BuiltinTopicDcpsSubscription

from cyclonedds.qos import Policy

from hand_runtime.dds.transport import delete_entity
from hand_runtime.names import ros_name_from_dds
from hand_runtime.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy


def _endpoints(participant: Any, publishers: bool) -> list[Any]:
    topic = BuiltinTopicDcpsPublication if publishers else BuiltinTopicDcpsSubscription
    for attempt in range(3):
        reader = BuiltinDataReader(participant, topic)
        try:
            return list(reader.read(N=10_000))
        except Exception:  # noqa: BLE001 - see below
            # cyclonedds' Python binding fails the whole read ("Callfunc endpoint
            # constructor errored") when an endpoint goes away while it is read (a peer
            # exiting): read again, the graph has moved on by then.
            if attempt == 2:
                raise
        finally:
            delete_entity(reader)
    return []


def discover(participant: Any, wait_s: float = 0.0) -> list[dict[str, Any]]:
    """Every remote and local endpoint as {kind, name, type, publisher, qos, user_data}."""
    if wait_s:
        time.sleep(wait_s)  # discovery is asynchronous: give SPDP/SEDP a moment
    found = []
    for publishers in (True, False):
        for ep in _endpoints(participant, publishers):
            parsed = ros_name_from_dds(ep.topic_name, ep.type_name)
            if parsed is None:
                continue
            kind, name, ros_type = parsed
            found.append({"kind": kind, "name": name, "type": ros_type, "publisher": publishers,
                          "qos": ep.qos, "participant": ep.participant_key})
    return found


def topic_names_and_types(participant: Any, wait_s: float = 0.0) -> list[tuple[str, list[str]]]:
    topics: dict[str, set[str]] = {}
    for ep in discover(participant, wait_s):
        if ep["kind"] == "topic":
            topics.setdefault(ep["name"], set()).add(ep["type"])
    return sorted((name, sorted(types)) for name, types in topics.items())


def service_names_and_types(participant: Any,
                            wait_s: float = 0.0) -> list[tuple[str, list[str]]]:
    services: dict[str, set[str]] = {}
    for ep in discover(participant, wait_s):
        if ep["kind"] == "service":
            services.setdefault(ep["name"], set()).add(ep["type"])
    return sorted((name, sorted(types)) for name, types in services.items())


def count_endpoints(participant: Any, dds_topic: str, publishers: bool) -> int:
    return sum(1 for ep in _endpoints(participant, publishers) if ep.topic_name == dds_topic)


@dataclass
class TopicEndpointInfo:
    """rclpy.topic_endpoint_info.TopicEndpointInfo, the fields the tools use."""

    topic_type: str
    qos_profile: QoSProfile
    endpoint_gid: bytes
    node_name: str = ""  # from ros_discovery_info, as rmw fills them ("" until announced)
    node_namespace: str = ""


def endpoints_info(participant: Any, topic: str, publishers: bool,
                   graph_reader: Any = None) -> list[TopicEndpointInfo]:
    owners = endpoint_nodes(graph_reader, publishers) if graph_reader is not None else {}
    out = []
    for ep in _endpoints(participant, publishers):
        parsed = ros_name_from_dds(ep.topic_name, ep.type_name)
        if parsed and parsed[0] == "topic" and parsed[1] == topic:
            gid = ep.key.bytes
            name, ns = owners.get(bytes(gid)[:16], ("", ""))
            out.append(TopicEndpointInfo(parsed[2], _profile(ep.qos), gid, name, ns))
    return out


def endpoint_nodes(graph_reader: Any, writers: bool) -> dict[bytes, tuple[str, str]]:
    """Endpoint gid (16 bytes) -> (node name, namespace), from ros_discovery_info."""
    node_names_and_namespaces(graph_reader)  # take what arrived
    out = {}
    for info in graph_reader.latest.values():
        for e in info.node_entities_info_seq:
            for gid in (e.writer_gid_seq if writers else e.reader_gid_seq):
                out[bytes(gid.data)[:16]] = (e.node_name, e.node_namespace)
    return out


def _profile(qos: Any) -> QoSProfile:
    reliability = ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.VOLATILE
    depth = 10
    for policy in qos:
        if policy == Policy.Reliability.BestEffort:
            reliability = ReliabilityPolicy.BEST_EFFORT
        elif policy == Policy.Durability.TransientLocal:
            durability = DurabilityPolicy.TRANSIENT_LOCAL
        elif isinstance(policy, Policy.History.KeepLast):
            depth = policy.depth
    return QoSProfile(depth=depth, reliability=reliability, durability=durability)


def node_names_and_namespaces(graph_reader: Any) -> list[tuple[str, str]]:
    """(name, namespace) of every node announced on ros_discovery_info so far."""
    from hand_runtime.messages import deserialize

    latest = graph_reader.latest
    for data, _ in graph_reader.reader.take(limit=1000):
        info = deserialize(data, "rmw_dds_common/msg/ParticipantEntitiesInfo")
        latest[bytes(info.gid.data)] = info
    return sorted({(e.node_name, e.node_namespace) for info in latest.values()
                   for e in info.node_entities_info_seq})

"""The process's ROS context on Cyclone: one participant, init/shutdown, the node graph."""

from __future__ import annotations

import signal
import sys
import time
from types import SimpleNamespace
from typing import Any

from cyclonedds.core import GuardCondition
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.qos import Policy, Qos

from hand_runtime import logger, messages
from hand_runtime.dds import config
from hand_runtime.dds.idl_mirror import mirror
from hand_runtime.dds.transport import RawReader, RawWriter, TopicCache, dds_qos, delete_entity
from hand_runtime.qos import DurabilityPolicy, QoSProfile, qos_profile_latched
from hand_runtime.ros_args import RosArgs, parse_ros_args

_GRAPH_TYPE = "rmw_dds_common/msg/ParticipantEntitiesInfo"


class Context:
    """What rclpy.init() creates: the participant and the parsed global arguments."""

    def __init__(self) -> None:
        self.args = RosArgs()
        self.participant: DomainParticipant | None = None
        self.topics: TopicCache | None = None
        self.guard: GuardCondition | None = None
        self.nodes: list[Any] = []
        self._domain: Domain | None = None
        self._graph_writer: RawWriter | None = None
        self._graph_reader: Any = None
        self._shutdown = True

    def init(self, args: list[str] | None = None, domain_id: int | None = None) -> None:
        if not self._shutdown:
            raise RuntimeError("context is already initialized (init called twice)")
        self.args = parse_ros_args(list(sys.argv[1:] if args is None else args))
        if self.args.log_level:
            logger.set_default_level(self.args.log_level)
        logger.set_named_levels(self.args.log_levels)
        domain = config.domain_id() if domain_id is None else domain_id
        self._domain = Domain(domain, config.cyclone_config() or None)
        self.participant = DomainParticipant(domain, qos=Qos(Policy.Userdata(b"enclave=/;")))
        self.topics = TopicCache(self.participant)
        self.guard = GuardCondition(self.participant)
        self._shutdown = False

    def ok(self) -> bool:
        return not self._shutdown

    def shutdown(self) -> None:
        if self._shutdown:
            return
        self._shutdown = True
        for node in list(self.nodes):
            node.destroy_node()
        if self.guard is not None:
            self.guard.set(True)
        if self.participant is not None:
            delete_entity(self.participant)  # deletes every child entity with it
        self.participant = None
        self._domain = None
        self._graph_writer = None
        self._graph_reader = None

    def wake(self) -> None:
        """Wake a spinning executor (new entities, shutdown)."""
        if self.guard is not None:
            self.guard.set(True)

    def graph_reader(self) -> Any:
        """A reader of ros_discovery_info, made on first use; keeps the latest per process."""
        if self._graph_reader is None:
            topic = self.topics.get("ros_discovery_info", mirror(_GRAPH_TYPE))
            qos = dds_qos(QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL),
                          _graph_user_data())
            self._graph_reader = SimpleNamespace(reader=RawReader(self.participant, topic, qos),
                                                 latest={})
            time.sleep(0.2)  # transient-local history arrives right after matching
        return self._graph_reader

    def publish_graph(self) -> None:
        """Announce node names and endpoint gids on ros_discovery_info (`ros2 node list`)."""
        if self.participant is None:
            return
        if self._graph_writer is None:
            topic = self.topics.get("ros_discovery_info", mirror(_GRAPH_TYPE))
            self._graph_writer = RawWriter(self.participant, topic,
                                           dds_qos(qos_profile_latched, _graph_user_data()))
        info_cls = messages.msg_type(_GRAPH_TYPE)
        node_cls = messages.msg_type("rmw_dds_common/msg/NodeEntitiesInfo")
        gid_cls = messages.msg_type("rmw_dds_common/msg/Gid")
        info = info_cls(gid=gid_cls(data=list(self.participant.guid.bytes)))
        for node in self.nodes:
            readers, writers = node._endpoint_gids()
            info.node_entities_info_seq.append(node_cls(
                node_namespace=node.get_namespace(), node_name=node.get_name(),
                reader_gid_seq=[gid_cls(data=list(g)) for g in readers],
                writer_gid_seq=[gid_cls(data=list(g)) for g in writers],
            ))
        self._graph_writer.write(messages.serialize(info))


def _graph_user_data() -> bytes:
    """ros_discovery_info carries a type hash too; without it every real ROS 2 process logs
    "Failed to parse type hash ... USER_DATA '(null)'" for each of our participants."""
    return f"typehash={messages.type_hash(_GRAPH_TYPE)};".encode()


default_context = Context()


def init(*, args: list[str] | None = None, context: Context | None = None,
         domain_id: int | None = None) -> None:
    """rclpy.init(): parse --ros-args, join the DDS domain, handle SIGTERM like SIGINT."""
    (context or default_context).init(args, domain_id)
    if signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None):
        signal.signal(signal.SIGTERM, _raise_interrupt)


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def ok(*, context: Context | None = None) -> bool:
    return (context or default_context).ok()


def shutdown(*, context: Context | None = None) -> None:
    (context or default_context).shutdown()


def try_shutdown(*, context: Context | None = None) -> None:
    shutdown(context=context)

"""rclpy.node.Node on Cyclone DDS: publishers, subscriptions, timers, parameters, services."""

from __future__ import annotations

import inspect
import time
import uuid
from typing import Any, Callable

from hand_runtime import messages, names
from hand_runtime.clock import Clock, Time
from hand_runtime.dds.context import Context, default_context
from hand_runtime.dds.idl_mirror import mirror
from hand_runtime.dds.transport import RawReader, RawWriter, dds_qos
from hand_runtime.logger import LEVELS, Logger
from hand_runtime.parameters import (
    Parameter, ParameterError, ParameterType, SetParametersResult, coerce,
)
from hand_runtime.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, as_profile
from hand_runtime.ros_args import parse_ros_args


class Publisher:
    def __init__(self, node: "Node", msg_type: Any, topic: str, qos: QoSProfile) -> None:
        self.msg_type = msg_type
        self.type_name = messages.type_name_of(msg_type)
        self.topic_name = topic
        self.qos_profile = qos
        self._writer = node._writer(names.dds_topic(topic), self.type_name, qos)

    @property
    def topic(self) -> str:
        return self.topic_name

    def publish(self, msg: Any) -> None:
        """Publish a message of this publisher's type, or its serialized CDR bytes."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            self._writer.write(bytes(msg))
            return
        if getattr(msg, "__msgtype__", None) != self.type_name:
            raise TypeError(f"publisher on '{self.topic_name}' takes {self.type_name}, "
                            f"got {type(msg).__name__}")
        self._writer.write(messages.serialize(msg))

    def get_subscription_count(self) -> int:
        return self._writer.matched_count()

    def wait_for_all_acked(self, timeout: Any = None) -> bool:
        """rclpy's Publisher.wait_for_all_acked: True once matched reliable readers have all
        data (a Duration; None or negative: wait up to a minute rather than forever)."""
        ns = getattr(timeout, "nanoseconds", -1)
        return self._writer.wait_for_acks(ns if ns >= 0 else 60_000_000_000)

    def destroy(self) -> None:
        self._writer.close()


class Subscription:
    def __init__(self, node: "Node", msg_type: Any, topic: str, callback: Callable[[Any], None],
                 qos: QoSProfile, raw: bool) -> None:
        self.msg_type = msg_type
        self.type_name = messages.type_name_of(msg_type)
        self.topic_name = topic
        self.callback = callback
        self.raw = raw
        self.qos_profile = qos
        self._with_info = _takes_message_info(callback)
        self._reader = node._reader(names.dds_topic(topic), self.type_name, qos)

    def dispatch(self) -> int:
        """Deliver every pending sample to the callback; the count delivered."""
        samples = self._reader.take()
        for data, info in samples:
            msg = data if self.raw else messages.deserialize(data, self.type_name)
            if self._with_info:
                # rclpy's MessageInfo (Jazzy): unix ns stamped by the writer and on take.
                self.callback(msg, {"source_timestamp": info.source_timestamp,
                                    "received_timestamp": time.time_ns()})
            else:
                self.callback(msg)
        return len(samples)

    def get_publisher_count(self) -> int:
        return self._reader.matched_count()

    def destroy(self) -> None:
        self._reader.close()


def _takes_message_info(callback: Callable[..., None]) -> bool:
    """True for a callback of (msg, msg_info), as rclpy decides which form to call."""
    try:
        inspect.signature(callback).bind(object())
        return False
    except TypeError:
        pass
    except ValueError:
        return False  # a builtin without a signature: call it with the message only
    try:
        inspect.signature(callback).bind(object(), object())
        return True
    except TypeError:
        return False


class Timer:
    """Periodic callback on the node's clock (sim time when use_sim_time is on)."""

    def __init__(self, period_s: float, callback: Callable[[], None], clock: Clock) -> None:
        if period_s <= 0:
            raise ValueError(f"timer period must be > 0 s, got {period_s}")
        self.timer_period_ns = int(period_s * 1e9)
        self.callback = callback
        self._clock = clock
        self._sim = clock.use_sim_time
        self._next = self._now() + self.timer_period_ns
        self.cancelled = False

    def _now(self) -> int:
        sim = self._clock.use_sim_time
        now = self._clock.now().nanoseconds if sim else time.monotonic_ns()
        if sim != self._sim:
            # use_sim_time was switched: the old deadline is on the other time line, so
            # start the period afresh on the new one (rcl resets timers on a time jump).
            self._sim = sim
            self._next = now + self.timer_period_ns
        return now

    @property
    def clock(self) -> Clock:
        return self._clock

    def time_until_call_ns(self) -> int | None:
        if self.cancelled:
            return None
        self._now()
        if self._clock.use_sim_time:
            return 0 if self._now() >= self._next else 5_000_000  # re-check as /clock moves
        return max(0, self._next - self._now())

    def call_if_due(self) -> bool:
        if self.cancelled:
            return False
        now = self._now()
        if now < self._next:
            return False
        # Skip missed periods rather than bursting, as rcl timers do.
        missed = (now - self._next) // self.timer_period_ns
        self._next += (missed + 1) * self.timer_period_ns
        self.callback()
        return True

    def cancel(self) -> None:
        self.cancelled = True

    def reset(self) -> None:
        self.cancelled = False
        self._next = self._now() + self.timer_period_ns

    def is_canceled(self) -> bool:
        return self.cancelled

    def destroy(self) -> None:
        self.cancel()


class Node:
    """The subset of rclpy.node.Node that the hand nodes use."""

    def __init__(self, node_name: str, *, namespace: str | None = None,
                 context: Context | None = None, cli_args: list[str] | None = None,
                 parameter_overrides: list[Parameter] | None = None,
                 allow_undeclared_parameters: bool = False,
                 automatically_declare_parameters_from_overrides: bool = False,
                 start_parameter_services: bool = True, enable_rosout: bool = True,
                 **_: Any) -> None:
        self.context = context or default_context
        if not self.context.ok():
            raise RuntimeError("hand_runtime.init() must be called before creating a node")
        local = parse_ros_args(["--ros-args", *cli_args]) if cli_args else None
        self._remaps = (local.remaps if local else []) + self.context.args.remaps
        name = names.special_remap(self._remaps, "__node", node_name) or node_name
        self._name = names.validate_node_name(name)
        ns = names.special_remap(self._remaps, "__ns", node_name) or namespace
        self._namespace = names.normalize_namespace(ns)
        self._overrides: dict[str, Any] = self.context.args.parameter_overrides(
            self._name, self.get_fully_qualified_name())
        if local:
            self._overrides.update(local.parameter_overrides(self._name,
                                                             self.get_fully_qualified_name()))
        for p in parameter_overrides or []:
            self._overrides[p.name] = p.value
        self._params: dict[str, Parameter] = {}
        self._descriptors: dict[str, Any] = {}
        self._allow_undeclared = allow_undeclared_parameters
        self._param_callbacks: list[Callable[[list[Parameter]], SetParametersResult]] = []
        self._logger = Logger(self.get_fully_qualified_name().lstrip("/").replace("/", "."))
        self._clock = Clock()
        self.publishers: list[Publisher] = []
        self.subscriptions: list[Subscription] = []
        self.timers: list[Timer] = []
        self.services: list[Any] = []
        self.clients: list[Any] = []
        self._raw_endpoints: list[RawReader | RawWriter] = []
        self._clock_sub: Subscription | None = None
        self.entities_version = 0  # bumped on every change, so executors re-read the lists
        self.context.nodes.append(self)
        self.declare_parameter("use_sim_time", False)
        self._apply_sim_time(self.get_parameter("use_sim_time").value)
        if start_parameter_services:
            from hand_runtime.dds.parameter_services import ParameterServices
            self._parameter_services = ParameterServices(self)
        if enable_rosout:
            self._rosout = self.create_publisher(
                messages.msg_type("rcl_interfaces/msg/Log"), "/rosout",
                QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL))
            self._logger.sink = self._to_rosout
        self.context.publish_graph()

    # -- names ---------------------------------------------------------------------------
    def get_name(self) -> str:
        return self._name

    def get_namespace(self) -> str:
        return self._namespace

    def get_fully_qualified_name(self) -> str:
        return self._namespace.rstrip("/") + "/" + self._name

    def resolve_topic_name(self, topic: str, *, only_expand: bool = False) -> str:
        expanded = names.expand_topic_name(topic, self._name, self._namespace)
        if only_expand:
            return expanded
        return names.remap_name(expanded, self._remaps, self._name, self._namespace)

    resolve_service_name = resolve_topic_name

    # -- endpoints -----------------------------------------------------------------------
    def _user_data(self, type_name: str, extra: str = "") -> bytes:
        return f"{extra}typehash={messages.type_hash(type_name)};".encode()

    def _endpoint(self, kind: type, dds_topic: str, type_name: str, qos: QoSProfile, *,
                  header: bool = False, extra: str = "") -> Any:
        """A RawReader or RawWriter owned by this node (closed with it)."""
        topic = self.context.topics.get(dds_topic, mirror(type_name, header))
        endpoint = kind(self.context.participant, topic,
                        dds_qos(qos, self._user_data(type_name, extra)))
        self._raw_endpoints.append(endpoint)
        return endpoint

    def _writer(self, *args: Any, **kwargs: Any) -> RawWriter:
        return self._endpoint(RawWriter, *args, **kwargs)

    def _reader(self, *args: Any, **kwargs: Any) -> RawReader:
        return self._endpoint(RawReader, *args, **kwargs)

    def _endpoint_gids(self) -> tuple[list[bytes], list[bytes]]:
        readers = [e.guid for e in self._raw_endpoints if isinstance(e, RawReader)]
        writers = [e.guid for e in self._raw_endpoints if isinstance(e, RawWriter)]
        return readers, writers

    def _graph_changed(self) -> None:
        self.entities_version += 1
        self.context.publish_graph()
        self.context.wake()

    def create_publisher(self, msg_type: Any, topic: str, qos_profile: QoSProfile | int,
                         **_: Any) -> Publisher:
        pub = Publisher(self, msg_type, self.resolve_topic_name(topic), as_profile(qos_profile))
        self.publishers.append(pub)
        self._graph_changed()
        return pub

    def create_subscription(self, msg_type: Any, topic: str, callback: Callable[[Any], None],
                            qos_profile: QoSProfile | int, *, raw: bool = False,
                            **_: Any) -> Subscription:
        sub = Subscription(self, msg_type, self.resolve_topic_name(topic), callback,
                           as_profile(qos_profile), raw)
        self.subscriptions.append(sub)
        self._graph_changed()
        return sub

    def create_timer(self, timer_period_sec: float, callback: Callable[[], None],
                     callback_group: Any = None, clock: Clock | None = None,
                     **_: Any) -> Timer:
        """A timer on the node's clock, or on `clock` (e.g. a STEADY_TIME clock, which
        keeps running whatever use_sim_time says)."""
        timer = Timer(timer_period_sec, callback, clock or self._clock)
        self.timers.append(timer)
        self.entities_version += 1
        self.context.wake()
        return timer

    def create_service(self, srv_type: Any, srv_name: str, callback: Callable[[Any, Any], Any],
                       **_: Any) -> Any:
        from hand_runtime.dds.services import Service
        service = Service(self, srv_type, self.resolve_service_name(srv_name), callback,
                          uuid.uuid4().hex)
        self.services.append(service)
        self._graph_changed()
        return service

    def create_client(self, srv_type: Any, srv_name: str, **_: Any) -> Any:
        from hand_runtime.dds.services import Client
        client = Client(self, srv_type, self.resolve_service_name(srv_name), uuid.uuid4().hex)
        self.clients.append(client)
        self._graph_changed()
        return client

    def destroy_publisher(self, pub: Publisher) -> None:
        self.publishers.remove(pub)
        pub.destroy()

    def destroy_subscription(self, sub: Subscription) -> None:
        self.subscriptions.remove(sub)
        self.entities_version += 1
        sub.destroy()

    def destroy_timer(self, timer: Timer) -> None:
        self.timers.remove(timer)
        self.entities_version += 1
        timer.destroy()

    def destroy_node(self) -> None:
        if self in self.context.nodes:
            self.context.nodes.remove(self)
            try:
                self.context.publish_graph()
            except Exception:  # noqa: BLE001 - stopping half-started (a signal in init)
                pass
        for endpoint in self._raw_endpoints:
            try:
                endpoint.close()
            except Exception:  # noqa: BLE001 - already deleted with the participant
                pass
        self._raw_endpoints.clear()
        self._logger.sink = None  # logging after destroy_node still prints, never raises
        self.entities_version += 1
        self.publishers.clear()
        self.subscriptions.clear()
        self.timers.clear()
        self.services.clear()
        self.clients.clear()

    # -- graph ---------------------------------------------------------------------------
    def get_topic_names_and_types(self) -> list[tuple[str, list[str]]]:
        from hand_runtime.dds.graph import topic_names_and_types
        return topic_names_and_types(self.context.participant)

    def get_node_names_and_namespaces(self) -> list[tuple[str, str]]:
        from hand_runtime.dds.graph import node_names_and_namespaces
        return node_names_and_namespaces(self.context.graph_reader())

    def get_service_names_and_types(self) -> list[tuple[str, list[str]]]:
        from hand_runtime.dds.graph import service_names_and_types
        return service_names_and_types(self.context.participant)

    def get_publishers_info_by_topic(self, topic: str) -> list[Any]:
        from hand_runtime.dds.graph import endpoints_info
        return endpoints_info(self.context.participant, self.resolve_topic_name(topic), True,
                              self.context.graph_reader())

    def get_subscriptions_info_by_topic(self, topic: str) -> list[Any]:
        from hand_runtime.dds.graph import endpoints_info
        return endpoints_info(self.context.participant, self.resolve_topic_name(topic), False,
                              self.context.graph_reader())

    def count_publishers(self, topic: str) -> int:
        from hand_runtime.dds.graph import count_endpoints
        return count_endpoints(self.context.participant, names.dds_topic(
            self.resolve_topic_name(topic)), publishers=True)

    def count_subscribers(self, topic: str) -> int:
        from hand_runtime.dds.graph import count_endpoints
        return count_endpoints(self.context.participant, names.dds_topic(
            self.resolve_topic_name(topic)), publishers=False)

    # -- logging and time ----------------------------------------------------------------
    def get_logger(self) -> Logger:
        return self._logger

    def _to_rosout(self, level: str, name: str, message: str, file: str, line: int) -> None:
        """Each log record also goes to /rosout (rcl_interfaces/Log), as rcl does."""
        log = messages.msg_type("rcl_interfaces/msg/Log")(
            level=LEVELS[level], name=name, msg=message, file=file, line=line)
        log.stamp = self._clock.now().to_msg()
        self._rosout.publish(log)

    def get_clock(self) -> Clock:
        return self._clock

    def _apply_sim_time(self, enabled: bool) -> None:
        self._clock.use_sim_time = bool(enabled)
        if enabled and self._clock_sub is None:
            clock_type = messages.msg_type("rosgraph_msgs/msg/Clock")
            # rclpy's time source listens best effort, so any /clock publisher matches.
            self._clock_sub = self.create_subscription(
                clock_type, "/clock",
                lambda m: self._clock.set_sim_time(Time.from_msg(m.clock).nanoseconds),
                QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))

    # -- parameters ----------------------------------------------------------------------
    def declare_parameter(self, name: str, value: Any = None, descriptor: Any = None,
                          ignore_override: bool = False) -> Parameter:
        if name in self._params:
            raise ParameterError(f"parameter '{name}' is already declared")
        type_ = ParameterType.from_value(value)
        if not ignore_override and name in self._overrides:
            value = coerce(name, type_, self._overrides[name])
        param = Parameter(name, None if value is not None else type_, value)
        self._params[name] = param
        self._descriptors[name] = descriptor
        return param

    def declare_parameters(self, namespace: str, parameters: list[tuple]) -> list[Parameter]:
        prefix = f"{namespace}." if namespace else ""
        return [self.declare_parameter(prefix + p[0], *p[1:]) for p in parameters]

    def has_parameter(self, name: str) -> bool:
        return name in self._params

    def get_parameter(self, name: str) -> Parameter:
        if name not in self._params:
            if self._allow_undeclared:
                return Parameter(name, ParameterType.NOT_SET, None)
            raise ParameterError(f"parameter '{name}' has not been declared")
        return self._params[name]

    def get_parameters(self, names_: list[str]) -> list[Parameter]:
        return [self.get_parameter(n) for n in names_]

    def get_parameter_descriptor(self, name: str) -> Any:
        return self._descriptors.get(name)

    def add_on_set_parameters_callback(
            self, callback: Callable[[list[Parameter]], SetParametersResult]) -> None:
        self._param_callbacks.append(callback)

    def set_parameters(self, parameters: list[Parameter]) -> list[SetParametersResult]:
        return [self._set_one(p) for p in parameters]

    def _set_one(self, param: Parameter) -> SetParametersResult:
        if param.name not in self._params and not self._allow_undeclared:
            return SetParametersResult(False, f"parameter '{param.name}' is not declared")
        declared = self._params.get(param.name)
        if getattr(self._descriptors.get(param.name), "read_only", False):
            # rclpy's words (Node._apply_descriptor), checked before type and callbacks
            return SetParametersResult(
                False, f"Trying to set a read-only parameter: {param.name}.")
        try:
            value = coerce(param.name, declared.type_, param.value) if declared else param.value
        except ParameterError as exc:
            return SetParametersResult(False, str(exc))
        new = Parameter(param.name, None, value)
        for callback in self._param_callbacks:
            result = callback([new])
            if not result.successful:
                return result
        self._params[param.name] = new
        if param.name == "use_sim_time":
            self._apply_sim_time(bool(value))
        return SetParametersResult(True, "")

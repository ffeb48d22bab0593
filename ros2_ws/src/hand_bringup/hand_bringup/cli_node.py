"""The short-lived rclpy node behind the `hand` tools that join DDS (topic, service, node,
param, grasp, teleop), and what they share: names, waiting for discovery, one-shot sends.

Discovery takes time: a new participant sees a running one 0-3.7 s after it starts (Fast
DDS on loopback, measured here: the running one answers at its periodic announcement,
every 3 s by default, and the endpoints follow). So the graph tools wait until the graph has settled (what they look
for seen and nothing new for SETTLE_S; a listing, any peer) rather than for a fixed time,
or for all of an explicit --spin-time; one-shot senders wait for their subscribers, let
the matching settle, and stay until the sample is acknowledged.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from hand_bringup.cli import Stopped
from hand_runtime.cli_errors import UsageError

# The end of each DDS tool's --help.
DDS_NOTE = """
runtime: rclpy, as a hidden node _hand_<tool>_<pid>. DDS stays on loopback (the
workspace's Fast DDS profile, set before rclpy.init) unless you set
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET or FASTRTPS_DEFAULT_PROFILES_FILE; ROS_DOMAIN_ID
picks the domain."""

SETTLE_S = 0.3  # the graph counts as settled when it has not changed for this long
ANNOUNCE_S = 3.0  # Fast DDS's participant announcement period (the loopback profile's)
# By then every peer running when this node joined has been found: its next announcement
# and the endpoint exchange after it (measured here: the last endpoints matched 3.7 s after
# joining). The longest a graph tool waits by default (--spin-time).
SPIN_TIME_S = ANNOUNCE_S + 1.0
# The longest a one-shot sender waits for its samples to be acknowledged: a reader that
# had not yet matched the writer when it sent gets the sample at the writer's next
# heartbeat (every 3 s in Fast DDS by default). A reader that took the sample and left at
# once (ros2 topic echo --once on Cyclone) never acknowledges it, and Fast DDS sees it gone
# only when its lease ends (10 s): so this is a bound, not a proof of loss.
LINGER_S = 5.0
_joined_at = [0.0]  # when this process's node joined DDS (one node per process)


@contextmanager
def cli_node(kind: str) -> Iterator[Any]:
    """Join the DDS domain as the hidden node `_hand_<kind>_<pid>` (as ros2cli's `_ros2cli_`
    nodes are hidden), in the default rclpy context; leave it on the way out.

    SIGINT and SIGTERM are rclpy's: they shut the context down, so `rclpy.ok()` turns false
    and a spin ends with ExternalShutdownException, never a KeyboardInterrupt raised inside
    one of rclpy's C++ calls. The command then ends with Stopped (exit 128 + signal), also
    when its body returned normally."""
    import rclpy
    from rclpy.node import Node

    stopped: list[int] = []
    # Python's own handlers become no-ops that note the signal; rclpy's, installed by
    # init on top, shut the context down and then call these.
    previous = {s: signal.signal(s, lambda signum, _frame: stopped.append(signum))
                for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        rclpy.init(args=[])
        try:
            node = Node(f"_hand_{kind}_{os.getpid()}", start_parameter_services=False,
                        enable_rosout=False)
            _joined_at[0] = time.monotonic()
            yield node
        except Exception:  # noqa: BLE001
            # After a signal every call into the shut-down context fails (ExternalShutdown-
            # Exception from a spin, RCLError "context is invalid" from a graph query):
            # that is the stop itself. Without one, an error is an error.
            if not stopped:
                raise
        finally:
            try:
                if node is not None:
                    node.destroy_node()
            except Exception:  # noqa: BLE001 - after a signal's shutdown, best effort
                pass
    finally:
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if stopped:
        raise Stopped(stopped[0])


def running() -> bool:
    """False once a signal has shut the context down."""
    import rclpy

    return rclpy.ok()


# -- names ---------------------------------------------------------------------------------

def _reason(exc: Exception) -> str:
    """rcl's message without its source location and caret drawing: one line."""
    text = str(exc).split(", at /")[0].splitlines()[0]
    return text.split(": ", 1)[-1] if text.startswith("Invalid ") else text


def topic_name(name: str, what: str = "topic") -> str:
    """`name` made absolute (a relative name is taken from `/`, as ros2cli's nodes are in
    the root namespace); UsageError naming the rule it breaks."""
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name

    try:
        full = expand_topic_name(name, "hand", "/")
        validate_full_topic_name(full)
    except Exception as exc:  # noqa: BLE001 - rcl raises ValueError or its own exceptions
        raise UsageError(f"invalid {what} name '{name}': {_reason(exc)}") from None
    return full


def node_name(name: str) -> str:
    """A fully qualified node name (`hand_sim` -> `/hand_sim`, as ros2 node does)."""
    return topic_name(name if name.startswith("/") else "/" + name, "node")


def namespace(ns: str) -> str:
    """`ns` as an absolute namespace without a trailing slash (`left_hand/` ->
    `/left_hand`); ValueError when rcl would refuse it."""
    from rclpy.validate_namespace import validate_namespace

    full = "/" + ns.strip("/")
    try:
        validate_namespace(full)
    except Exception as exc:  # noqa: BLE001
        raise ValueError(f"invalid namespace '{ns}': {_reason(exc)}") from None
    return full


def in_namespace(ns: str, name: str) -> str:
    """`<ns>/<name>` for a namespace like `/hand`; ValueError if either is malformed."""
    full = namespace(ns)
    try:
        return topic_name(f"{full.rstrip('/')}/{name}")
    except UsageError as exc:
        raise ValueError(str(exc)) from None


def yaml_mapping(text: str, what: str) -> dict[str, Any]:
    """A request or message given as YAML on the command line ("{data: true}")."""
    import yaml

    try:
        values = yaml.safe_load(text) if text.strip() else {}
    except yaml.YAMLError as exc:
        raise UsageError(f"{what} YAML is malformed: "
                         f"{str(exc).strip().splitlines()[0]}") from None
    if values is None:
        return {}
    if not isinstance(values, dict):
        raise UsageError(f"{what} YAML must be a mapping, got {values!r}")
    return values


# -- discovery -----------------------------------------------------------------------------

def peers_seen(node: Any) -> bool:
    """Whether discovery has shown any node besides this one."""
    own = (node.get_name(), node.get_namespace())
    return any(entry != own for entry in node.get_node_names_and_namespaces())


def settled(node: Any, snapshot: Callable[[], Any], spin_time: float | None,
            ready: Callable[[], bool] | None = None, quiet_s: float = SETTLE_S) -> Any:
    """`snapshot()` once discovery has settled: `ready()` holds and the snapshot has not
    changed for `quiet_s`; at most `spin_time` (None: SPIN_TIME_S) seconds.

    A listing (no `ready`) is ready once a peer has been seen; but peers answer at their
    own announcement times, 0-3 s apart, so a quiet spell does not prove it complete. With
    `spin_time` given it therefore waits all of it, as ros2cli's --spin-time does."""
    if ready is None:
        ready = (lambda: False) if spin_time is not None else (lambda: peers_seen(node))
    limit = SPIN_TIME_S if spin_time is None else spin_time
    start = time.monotonic()
    last, since = snapshot(), start
    while running() and time.monotonic() - start < limit:
        if time.monotonic() - since >= quiet_s and ready():
            break
        time.sleep(0.02)
        current = snapshot()
        if current != last:
            last, since = current, time.monotonic()
    return snapshot() if running() else last


def wait_for_type(node: Any, name: str, timeout: float, services: bool = False) -> str | None:
    """The type of topic (or service) `name` once discovery has seen it, else None."""
    deadline = time.monotonic() + timeout
    while running():
        found = node.get_service_names_and_types() if services else \
            node.get_topic_names_and_types()
        for topic, types in found:
            if topic == name and types:
                return types[0]
        if time.monotonic() >= deadline:
            return None
        time.sleep(0.05)
    return None


def wait_for_server(node: Any, client: Any, timeout: float) -> bool:
    """Wait for the service, then spin a moment: the client sees the server before the
    server has surely seen the client's reply reader, and a server on rmw_cyclonedds drops
    a reply to a reader it has not matched yet (likely on a loaded machine)."""
    import rclpy

    if not client.wait_for_service(timeout_sec=timeout):
        return False
    end = time.monotonic() + SETTLE_S
    while running() and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    return True


def call(node: Any, client: Any, request: Any, timeout: float) -> Any:
    """One call: call_async, then spin until the response (None after `timeout`)."""
    import rclpy

    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        client.remove_pending_request(future)
        return None
    return future.result()


def wait_for_subscribers(pub: Any, count: int, timeout: float | None = None) -> bool:
    """Wait until `pub` has matched `count` subscriptions (for ever with timeout None),
    then until every peer that was running when this node joined has been found
    (SPIN_TIME_S after joining) and no new subscription has matched for SETTLE_S.

    A one-shot message published at the first match misses the readers that match a
    moment later: a recorder subscribed up front in another process is found only when
    that process next announces itself."""
    deadline = None if timeout is None else time.monotonic() + timeout
    while pub.get_subscription_count() < count:
        if not running() or (deadline is not None and time.monotonic() >= deadline):
            return False
        time.sleep(0.02)
    matched, since = pub.get_subscription_count(), time.monotonic()
    heard_all = max(_joined_at[0] + SPIN_TIME_S, since)
    limit = heard_all + 1.0  # readers that keep coming and going do not hold it for ever
    while running() and time.monotonic() < limit and (
            time.monotonic() < heard_all or time.monotonic() - since < SETTLE_S):
        time.sleep(0.02)
        if pub.get_subscription_count() != matched:
            matched, since = pub.get_subscription_count(), time.monotonic()
    return True


def linger(pub: Any, timeout: float = LINGER_S) -> bool:
    """Stay until every matched reliable reader has acknowledged what `pub` sent (True),
    or `timeout` passes (False): a writer that goes away at once can take its last sample
    with it before a reader, such as a recorder, has it."""
    from rclpy.duration import Duration

    return bool(pub.wait_for_all_acked(Duration(seconds=timeout)))


def list_names(kind: str, spin_time: float | None, show_types: bool) -> int:
    """`hand topic list` / `hand service list`: what discovery shows once it has settled."""
    with cli_node(kind) as node:
        query = node.get_service_names_and_types if kind == "service" else \
            node.get_topic_names_and_types
        for name, types in settled(node, query, spin_time):
            print(f"{name} [{', '.join(types)}]" if show_types else name)
    return 0


def add_spin_time(parser: Any) -> None:
    """The --spin-time option of the commands that read the graph (as ros2cli's)."""
    parser.add_argument("--spin-time", type=float, default=None, metavar="S",
                        help="wait this long for DDS discovery (a listing then shows all it "
                             "found); default: until a peer is seen and nothing new appears "
                             f"for {SETTLE_S:g} s, at most {SPIN_TIME_S:g} s")

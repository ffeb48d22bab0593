"""Our runtime (wheel rclpy on Fast DDS, the workspace's loopback profile) against a real
ROS 2 Jazzy of another vendor (rclpy on rmw_cyclonedds_cpp, the ros2 CLI).

One real rclpy peer process (jazzy_peer.py) runs from the peer's own environment (its venv,
never ours: the wheels and a sourced Jazzy must not share an interpreter) and serves the
whole module; `ros2` CLI calls run with --no-daemon. Skipped with one reason where no Jazzy
is available (HAND_ROS2_JAZZY or a sourced Jazzy); with HAND_REQUIRE_ROS2=1 (CI) that is a
failure instead.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import rclpy
from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from rclpy.time import Time as RclTime
from rosgraph_msgs.msg import Clock
from rosidl_parser import definition as d
from std_msgs.msg import String, UInt32

from hand_runtime.testing import PARSE_WARNING, NodeProcess, require_ros2, run_ros2, spin_until
from hand_runtime.type_names import msg_type

PEER = str(Path(__file__).with_name("jazzy_peer.py"))
# Every message type the nodes put on the wire (and Char/String, the char and string cases).
RELAY = [
    "sensor_msgs/msg/JointState", "geometry_msgs/msg/WrenchStamped",
    "rosgraph_msgs/msg/Clock", "tf2_msgs/msg/TFMessage", "diagnostic_msgs/msg/DiagnosticArray",
    "std_msgs/msg/Bool", "std_msgs/msg/Char", "std_msgs/msg/String",
    "trajectory_msgs/msg/JointTrajectory", "rcl_interfaces/msg/Log",
    "visualization_msgs/msg/MarkerArray", "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo",
]


def sample_message(cls, depth: int = 0):
    """A message with every field set to a non-default value (nested messages filled,
    sequences of two), so a round trip that drops or garbles a field is caught."""
    msg = cls()
    for i, (field, t) in enumerate(zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES)):
        setattr(msg, field, _sample(t, i, depth))
    return msg


def _sample(t, i: int, depth: int):
    if isinstance(t, d.NamespacedType):
        return sample_message(msg_type("/".join([*t.namespaces, t.name])), depth + 1)
    if isinstance(t, d.AbstractNestedType):
        count = t.size if isinstance(t, d.Array) else (0 if depth > 2 else 2)
        if isinstance(t, d.BoundedSequence):
            count = min(count, t.maximum_size)
        return [_sample(t.value_type, i + j, depth + 1) for j in range(count)]
    if isinstance(t, d.AbstractGenericString):
        text = f"s{i}"
        return text[: t.maximum_size] if getattr(t, "maximum_size", None) else text
    name = t.typename
    if name == "boolean":
        return True
    if name in ("float", "double"):
        return 0.5 + i
    if name in ("byte", "octet"):
        return bytes([(i + 1) % 100])
    return (i + 1) % 100


@pytest.fixture(scope="module")
def ros2_env():
    return require_ros2()


@pytest.fixture(scope="module")
def node():
    rclpy.init(args=[])
    n = rclpy.create_node("interop_probe", namespace="/interop_test")
    yield n
    n.destroy_node()
    rclpy.shutdown()


class Peer:
    """The rclpy peer process and its command/report topics."""

    def __init__(self, node, proc):
        self.node, self.proc, self.reports, self._id = node, proc, [], 0
        self.cmd = node.create_publisher(String, "/interop/cmd", _latched())
        node.create_subscription(String, "/interop/report",
                                 lambda m: self.reports.append(json.loads(m.data)), _latched())

    def command(self, op, timeout=20.0, **fields):
        self._id += 1
        ident = self._id
        self.cmd.publish(String(data=json.dumps({"op": op, "id": ident, **fields})))
        found = lambda: [r for r in self.reports if r.get("id") == ident]  # noqa: E731
        assert spin_until(self.node, lambda: bool(found()), timeout), \
            f"peer did not answer {op}:\n{self.proc.output[-2000:]}"
        return found()[0]


def _latched():
    return QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture(scope="module")
def peer(ros2_env, node):
    # "python3" of the peer's environment: its venv is first on that PATH
    with NodeProcess(["python3", PEER, json.dumps(RELAY)], env=ros2_env) as proc:
        p = Peer(node, proc)
        assert spin_until(node, lambda: any(r["op"] == "ready" for r in p.reports), 30), \
            f"the rclpy peer did not start:\n{proc.output[-3000:]}"
        yield p
        assert PARSE_WARNING not in proc.output, proc.output[-3000:]


# -- topics ---------------------------------------------------------------------------------
def test_every_node_message_type_round_trips_through_rclpy(node, peer):
    """We publish on Fast DDS, the Cyclone peer's rclpy decodes and re-encodes, we decode:
    every field of every type the nodes send comes back equal."""
    pending = {}
    for name in RELAY:
        short = name.rsplit("/", 1)[1]
        cls = msg_type(name)
        got = []
        node.create_subscription(cls, f"/interop/out/{short}", got.append, 10, raw=True)
        pub = node.create_publisher(cls, f"/interop/in/{short}", 10)
        pending[name] = (pub, sample_message(cls), got)

    def all_back():
        missing = [n for n, (pub, msg, got) in pending.items() if not got]
        for n in missing:
            pending[n][0].publish(pending[n][1])
        return not missing

    assert spin_until(node, all_back, 30), [n for n, v in pending.items() if not v[2]]
    for name, (_pub, sent, got) in pending.items():
        assert deserialize_message(bytes(got[0]), msg_type(name)) == sent, name


def test_transient_local_late_joiner_gets_depth_samples_both_ways(node, peer):
    """Transient-local history of depth 5 reaches a late joiner across vendors, both ways."""
    tl5 = QoSProfile(depth=5, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = node.create_publisher(String, "/interop/ours_latched", tl5)
    for i in range(7):
        pub.publish(String(data=f"ours{i}"))
    report = peer.command("late_sub", topic="/interop/ours_latched", depth=5)
    assert report["data"] == [f"ours{i}" for i in range(2, 7)]

    peer.command("tl_pub", topic="/interop/peer_latched", depth=5, count=5)
    got = []
    node.create_subscription(String, "/interop/peer_latched", lambda m: got.append(m.data), tl5)
    assert spin_until(node, lambda: len(got) >= 5, 10)
    assert got == [f"tl{i}" for i in range(5)]


def test_best_effort_writer_matches_best_effort_reader_not_reliable(node, peer):
    """A best-effort peer writer reaches our best-effort reader, never a reliable one."""
    reliable, best_effort = [], []
    r_sub = node.create_subscription(String, "/interop/be", reliable.append, 10)
    be_sub = node.create_subscription(String, "/interop/be", best_effort.append,
                                      qos_profile_sensor_data)
    peer.command("pub", topic="/interop/be", reliability="best_effort", count=20)
    assert spin_until(node, lambda: bool(best_effort), 10)
    assert not reliable
    assert be_sub.get_publisher_count() == 1 and r_sub.get_publisher_count() == 0


def test_clock_drives_a_real_rclpy_node_with_use_sim_time(node, peer):
    """Our /clock drives a real use_sim_time node: its clock reads our time, its sim-time
    timer stands still while our time does."""
    clock_pub = node.create_publisher(Clock, "/clock", 10)
    now, ticks = [], []
    node.create_subscription(Time, "/interop/peer_now", now.append, 10)
    node.create_subscription(UInt32, "/interop/sim_ticks",
                             lambda m: ticks.append(m.data), 10)
    def publish(t_ns):
        clock_pub.publish(Clock(clock=RclTime(nanoseconds=t_ns).to_msg()))

    start = 1_000_500_000_000  # 1000.5 s
    assert spin_until(node, lambda: (publish(start), bool(now) and
                                     now[-1].sec * 10**9 + now[-1].nanosec == start)[1], 15)
    # sim time stands still: its sim-time timer does not fire
    spin_until(node, lambda: False, 0.3)
    held = len(ticks)
    spin_until(node, lambda: False, 0.6)
    assert len(ticks) == held
    # one second of sim time in 10 ms steps: its 0.1 s timer fires about ten times
    for step in range(1, 101):
        publish(start + step * 10_000_000)
        spin_until(node, lambda: False, 0.01)
    end = start + 1_000_000_000
    assert spin_until(node, lambda: now[-1].sec * 10**9 + now[-1].nanosec == end, 10)
    assert len(ticks) > held  # its timer ran on our time once it moved


# Services and parameters are not tested here: requests and replies do not cross between
# rmw_fastrtps and rmw_cyclonedds (Cyclone puts the request header in the payload, Fast DDS
# in the inline QoS: a Cyclone client's ListParameters is misread and times out, the reply
# fails with "failed to create array for field 'prefixes'"; upstream rmw_cyclonedds issue
# 577). tests/test_interop_system_ros.py drives our services and parameters with the real
# CLI where both sides use one RMW, as on a robot with a sourced Jazzy.


# -- graph, /rosout ---------------------------------------------------------------
def test_ros2_node_list_sees_us_and_we_see_it(node, peer, ros2_env):
    """`ros2 node list` sees our node and our graph sees the peer's (node names travel on
    ros_discovery_info across vendors; discovery across them takes a few seconds)."""
    out = run_ros2(node, ros2_env, ["node", "list", "--no-daemon", "--spin-time", "6"])
    assert "/interop_test/interop_probe" in out.split()
    assert ("jazzy_peer", "/interop") in node.get_node_names_and_namespaces()


def test_rosout_reaches_ros2_topic_echo(node, peer, ros2_env):
    """Our log lines reach `ros2 topic echo /rosout` across vendors."""
    with NodeProcess(["ros2", "topic", "echo", "/rosout", "rcl_interfaces/msg/Log", "--once",
                      "--no-daemon"], env=ros2_env) as echo:
        def printed():
            node.get_logger().info("hello from our node")
            return "hello from our node" in echo.output
        assert spin_until(node, printed, 30), echo.output
        assert "name: interop_test.interop_probe" in echo.output
    assert PARSE_WARNING not in echo.output


def test_no_type_hash_warning_from_the_real_peer(peer):
    spin_until(peer.node, lambda: False, 0.2)
    assert PARSE_WARNING not in peer.proc.output

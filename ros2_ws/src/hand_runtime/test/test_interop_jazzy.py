"""Our DDS backend against a real ROS 2 Jazzy (rclpy, rmw_cyclonedds_cpp, the ros2 CLI).

One real rclpy peer process (jazzy_peer.py) serves the whole module; `ros2` CLI calls run
with --no-daemon. Skipped with one reason where no Jazzy is available (HAND_ROS2_JAZZY or a
sourced Jazzy); with HAND_REQUIRE_ROS2=1 (CI) that is a failure instead.
"""

from __future__ import annotations

import glob
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import get_types_from_msg
from rosbags.typesys.base import Nodetype

import hand_runtime as rt
from hand_runtime import messages
from hand_runtime.testing import NodeProcess, spin_until

from hand_runtime.testing import PARSE_WARNING, require_ros2, run_ros2, sample_message

PEER = str(Path(__file__).with_name("jazzy_peer.py"))
# Every message type the nodes put on the wire (and Char/String, the char and string cases).
RELAY = [
    "sensor_msgs/msg/JointState", "geometry_msgs/msg/WrenchStamped",
    "rosgraph_msgs/msg/Clock", "tf2_msgs/msg/TFMessage", "diagnostic_msgs/msg/DiagnosticArray",
    "std_msgs/msg/Bool", "std_msgs/msg/Char", "std_msgs/msg/String",
    "trajectory_msgs/msg/JointTrajectory", "rcl_interfaces/msg/Log",
    "visualization_msgs/msg/MarkerArray", "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo",
]

pytestmark = pytest.mark.skipif(rt.BACKEND != "dds", reason="tests the DDS backend")


@pytest.fixture(scope="module")
def ros2_env():
    return require_ros2()


@pytest.fixture(scope="module")
def node():
    rt.init(args=[])
    n = rt.Node("interop_probe", namespace="/interop_test")
    yield n
    n.destroy_node()
    rt.shutdown()


class Peer:
    """The rclpy peer process and its command/report topics."""

    def __init__(self, node, proc):
        self.node, self.proc, self.reports, self._id = node, proc, [], 0
        String = messages.msg_type("std_msgs/msg/String")
        self.cmd = node.create_publisher(String, "/interop/cmd", _latched())
        node.create_subscription(String, "/interop/report",
                                 lambda m: self.reports.append(json.loads(m.data)), _latched())

    def command(self, op, timeout=20.0, **fields):
        self._id += 1
        ident = self._id
        String = messages.msg_type("std_msgs/msg/String")
        self.cmd.publish(String(data=json.dumps({"op": op, "id": ident, **fields})))
        found = lambda: [r for r in self.reports if r.get("id") == ident]  # noqa: E731
        assert spin_until(self.node, lambda: bool(found()), timeout), \
            f"peer did not answer {op}:\n{self.proc.output[-2000:]}"
        return found()[0]


def _latched():
    return rt.QoSProfile(depth=100, durability=rt.DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture(scope="module")
def peer(ros2_env, node):
    with NodeProcess([sys.executable, PEER, json.dumps(RELAY)], env=ros2_env) as proc:
        p = Peer(node, proc)
        assert spin_until(node, lambda: any(r["op"] == "ready" for r in p.reports), 30), \
            f"the rclpy peer did not start:\n{proc.output[-3000:]}"
        yield p
        assert PARSE_WARNING not in proc.output, proc.output[-3000:]


# -- type hashes: rosidl's share/<pkg>/<kind>/<Name>.json is the oracle --------------------
def _install_fielddefs(share: str) -> dict:
    """Every .msg and .srv of the install, parsed from its own text (not from our registry)."""
    defs: dict = {}
    for path in sorted(glob.glob(f"{share}/*/msg/*.msg")):
        pkg, name = path.split("/")[-3], Path(path).stem
        try:
            defs.update(get_types_from_msg(Path(path).read_text(), f"{pkg}/msg/{name}"))
        except Exception:  # noqa: BLE001 - wstring/wchar: rosbags cannot parse them
            pass
    for path in sorted(glob.glob(f"{share}/*/srv/*.srv")):
        pkg, name = path.split("/")[-3], Path(path).stem
        request, response = re.split(r"^---[ \t]*$", Path(path).read_text(), maxsplit=1,
                                     flags=re.M)
        base = f"{pkg}/srv/{name}"
        try:
            for half, text in (("_Request", request), ("_Response", response)):
                parsed = get_types_from_msg(text, f"{pkg}/msg/{name}{half}")
                defs[base + half] = parsed[f"{pkg}/msg/{name}{half}"]
                defs.update({k: v for k, v in parsed.items() if not k.endswith(half)})
        except Exception:  # noqa: BLE001
            continue
        event_info = (Nodetype.NAME, "service_msgs/msg/ServiceEventInfo")
        defs[base + "_Event"] = ([], [
            ("info", event_info),
            ("request", (Nodetype.SEQUENCE, ((Nodetype.NAME, base + "_Request"), 1))),
            ("response", (Nodetype.SEQUENCE, ((Nodetype.NAME, base + "_Response"), 1)))])
        defs[base] = ([], [(f"{h}_message", (Nodetype.NAME, f"{base}_{h.title()}"))
                           for h in ("request", "response", "event")])
    return defs


def test_type_hashes_equal_rosidl_for_every_type_in_the_install(ros2_env):
    share = ros2_env["AMENT_PREFIX_PATH"].split(":")[0] + "/share"
    truth = {}
    for path in glob.glob(f"{share}/*/*/*.json"):
        if path.split("/")[-2] in ("msg", "srv"):
            for entry in json.loads(Path(path).read_text())["type_hashes"]:
                truth[entry["type_name"]] = entry["hash_string"]
    assert len(truth) > 300
    ours = set(messages.all_type_names())
    # 1. every type our registry carries (what goes on the wire) hashes as rosidl does
    wrong = {n: messages.type_hash(n) for n in ours & set(truth)
             if messages.type_hash(n) != truth[n]}
    assert not wrong, wrong
    assert {"std_msgs/msg/Char", "rmw_dds_common/msg/Gid",
            "rmw_dds_common/msg/ParticipantEntitiesInfo"} <= ours & set(truth)
    assert len(ours & set(truth)) > 150
    # 2. every other type of the install, from its .msg/.srv text, through the same hash
    defs = _install_fielddefs(share)
    checked, wrong = 0, {}
    for name, expected in truth.items():
        try:
            got = messages.rihs01(defs, name)
        except KeyError:
            continue  # refers to a type rosbags could not parse (wstring, wchar)
        checked += 1
        if got != expected:
            wrong[name] = got
    assert not wrong, wrong
    assert checked > 0.9 * len(truth), f"only {checked} of {len(truth)} types checked"
    assert messages.type_hash("service_msgs/msg/ServiceEventInfo") == \
        truth["service_msgs/msg/ServiceEventInfo"]


# -- topics ---------------------------------------------------------------------------------
def test_every_node_message_type_round_trips_through_rclpy(node, peer):
    """We publish, rclpy decodes and re-encodes, we decode: equal values, equal bytes."""
    pending = {}
    for name in RELAY:
        short = name.rsplit("/", 1)[1]
        cls = rt.msg_type(name)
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
        assert messages.deserialize(got[0], name) == sent, name
        # rmw_cyclonedds pads its payload with zeros to a multiple of 4 bytes
        ours = messages.serialize(sent)
        assert bytes(got[0]) == ours + b"\0" * (-len(ours) % 4), name


def test_transient_local_late_joiner_gets_depth_samples_both_ways(node, peer):
    String = rt.msg_type("std_msgs/msg/String")
    tl5 = rt.QoSProfile(depth=5, durability=rt.DurabilityPolicy.TRANSIENT_LOCAL)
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
    String = rt.msg_type("std_msgs/msg/String")
    reliable, best_effort = [], []
    r_sub = node.create_subscription(String, "/interop/be", reliable.append, 10)
    be_sub = node.create_subscription(String, "/interop/be", best_effort.append,
                                      rt.qos_profile_sensor_data)
    peer.command("pub", topic="/interop/be", reliability="best_effort", count=20)
    spin_until(node, lambda: False, 0.5)
    assert best_effort and not reliable
    assert be_sub.get_publisher_count() == 1 and r_sub.get_publisher_count() == 0


def test_clock_drives_a_real_rclpy_node_with_use_sim_time(node, peer):
    clock_pub = node.create_publisher(rt.msg_type("rosgraph_msgs/msg/Clock"), "/clock", 10)
    Time = rt.msg_type("builtin_interfaces/msg/Time")
    now, ticks = [], []
    node.create_subscription(Time, "/interop/peer_now", now.append, 10)
    node.create_subscription(rt.msg_type("std_msgs/msg/UInt32"), "/interop/sim_ticks",
                             lambda m: ticks.append(m.data), 10)
    Clock = rt.msg_type("rosgraph_msgs/msg/Clock")

    def publish(t_ns):
        clock_pub.publish(Clock(clock=rt.Time(nanoseconds=t_ns).to_msg()))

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
    spin_until(node, lambda: False, 0.3)
    assert 7 <= len(ticks) - held <= 11, ticks
    assert now[-1].sec * 10**9 + now[-1].nanosec == start + 1_000_000_000


# -- services ---------------------------------------------------------------------------------
def test_real_clients_calling_at_once_get_every_reply(node, peer):
    """A real client calls as soon as it sees our request reader; our server must wait for
    its reply reader (as rmw_cyclonedds does) or the reply is lost."""
    calls = []

    def on_call(request, response):
        calls.append(1)
        response.success, response.message = True, "ours"
        return response

    node.create_service(rt.srv_type("std_srvs/srv/Trigger"), "/interop/ours_trigger", on_call)
    report = peer.command("call", service="/interop/ours_trigger",
                          type="std_srvs/srv/Trigger", times=8, timeout=60)
    assert report["replies"] == ["ours"] * 8


def test_our_client_calls_a_real_rclpy_service(node, peer):
    client = node.create_client(rt.srv_type("std_srvs/srv/Trigger"), "/interop/peer_trigger")
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(rt.srv_type("std_srvs/srv/Trigger").Request())
    rt.spin_until_future_complete(node, future, timeout_sec=5)
    assert future.done() and future.result().message == "peer"


def test_ros2_service_call_reaches_our_service(node, peer, ros2_env):
    srv = rt.srv_type("std_srvs/srv/SetBool")
    seen = []

    def on_call(request, response):
        seen.append(request.data)
        response.success, response.message = True, f"got {request.data}"
        return response

    node.create_service(srv, "/interop/ours_setbool", on_call)
    out = run_ros2(node, ros2_env, ["service", "call", "/interop/ours_setbool",
                                    "std_srvs/srv/SetBool", "{data: true}"])
    assert seen == [True]
    assert "success=True" in out and "got True" in out


# -- graph, parameters, /rosout ---------------------------------------------------------------
def test_ros2_node_list_sees_us_and_we_see_it(node, peer, ros2_env):
    out = run_ros2(node, ros2_env, ["node", "list", "--no-daemon", "--spin-time", "2"])
    assert "/interop_test/interop_probe" in out.split()
    assert ("jazzy_peer", "/interop") in node.get_node_names_and_namespaces()


def test_ros2_param_list_get_set_describe(node, peer, ros2_env):
    descriptor = rt.msg_type("rcl_interfaces/msg/ParameterDescriptor")
    node.declare_parameter("gain", 2.5, descriptor(description="loop gain, 1/s"))
    node.declare_parameter("frame", "palm", descriptor(description="frame", read_only=True))
    fq = "/interop_test/interop_probe"
    common = ["--no-daemon", "--spin-time", "2"]
    listed = run_ros2(node, ros2_env, ["param", "list", fq, *common]).split()
    assert {"gain", "frame", "use_sim_time"} <= set(listed)
    assert "Double value is: 2.5" in run_ros2(node, ros2_env, ["param", "get", fq, "gain",
                                                              *common])
    assert "Set parameter successful" in run_ros2(node, ros2_env,
                                                  ["param", "set", fq, "gain", "4.0", *common])
    assert node.get_parameter("gain").value == 4.0
    refused = run_ros2(node, ros2_env, ["param", "set", fq, "frame", "tip", *common],
                       check=False)
    assert "Setting parameter failed" in refused and node.get_parameter("frame").value == "palm"
    described = run_ros2(node, ros2_env, ["param", "describe", fq, "gain", *common])
    assert "Type: double" in described and "loop gain, 1/s" in described


def test_a_read_only_parameter_behaves_as_on_rclpy(node, peer, ros2_env):
    # The same read-only parameter on our node and on the real rclpy peer: `ros2 param
    # describe` and `ros2 param set` must say the same of both (rclpy refuses it before
    # any callback, with its own reason), and the value must stay.
    if not node.has_parameter("frame"):
        descriptor = rt.msg_type("rcl_interfaces/msg/ParameterDescriptor")
        node.declare_parameter("frame", "palm", descriptor(description="frame",
                                                           read_only=True))
    common = ["--no-daemon", "--spin-time", "2"]
    out = {}
    for fq in ("/interop_test/interop_probe", "/interop/jazzy_peer"):
        described = run_ros2(node, ros2_env, ["param", "describe", fq, "frame", *common])
        refused = run_ros2(node, ros2_env, ["param", "set", fq, "frame", "tip", *common],
                           check=False)
        out[fq] = (described.replace(fq, "NODE"), refused.replace(fq, "NODE"))
    ours, theirs = out.values()
    assert "Read only: true" in theirs[0]
    assert ours == theirs, out
    assert "Trying to set a read-only parameter: frame." in theirs[1]
    assert node.get_parameter("frame").value == "palm"


def test_rosout_reaches_ros2_topic_echo(node, peer, ros2_env):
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


# -- rclpy semantics: the same probe on both backends must print the same -------------------
PROBE = str(Path(__file__).with_name("semantics_probe.py"))
PROBE_PARAMS = """
probe: {ros__parameters: {bare: x}}
/hand/probe: {ros__parameters: {full: x}}
/**: {ros__parameters: {all: x}}
/hand/*: {ros__parameters: {star: x}}
/**/probe: {ros__parameters: {deep: x}}
/other/probe: {ros__parameters: {other_ns: x}}
"""


def test_parameters_params_files_log_levels_names_as_rclpy(ros2_env, tmp_path):
    """Type-mismatched override refused, params-file keys matched by full name, * and **,
    --log-level name:=level, name validation and ~, logging after destroy_node: our DDS
    backend and real rclpy give the same answers."""
    params = tmp_path / "probe.yaml"
    params.write_text(PROBE_PARAMS)
    argv = [sys.executable, PROBE, "--ros-args", "--params-file", str(params),
            "-p", "rate:=500", "--log-level", "hand.probe:=warn"]
    results = {}
    for backend in ("dds", "rclpy"):
        done = subprocess.run(argv, env={**ros2_env, "HAND_RMW": backend},
                              capture_output=True, text=True, timeout=60)
        lines = [ln for ln in done.stdout.splitlines() if ln.startswith("RESULT ")]
        assert lines, done.stdout + done.stderr
        results[backend] = json.loads(lines[0][len("RESULT "):])
    assert results["dds"] == results["rclpy"]
    assert results["rclpy"]["rate"] == "refused" and results["rclpy"]["bare"] == "unset"

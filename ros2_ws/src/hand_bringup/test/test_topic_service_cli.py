"""`hand topic` and `hand service` against real nodes in other processes."""

import subprocess
import sys
import time
from pathlib import Path

import pytest

import hand_runtime as rt
from hand_runtime.testing import NodeProcess

NODE = str(Path(__file__).with_name("talker_service_node.py"))
HAND = [sys.executable, "-m", "hand_bringup"]


def hand(*args, timeout=30):
    return subprocess.run([*HAND, *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def talker():
    with NodeProcess([sys.executable, NODE]) as proc:
        time.sleep(0.5)
        yield proc


def test_pub_once_reaches_echo_once():
    echo = subprocess.Popen([*HAND, "topic", "echo", "/hand/estop", "std_msgs/msg/Bool",
                             "--once"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    time.sleep(0.5)
    pub = hand("topic", "pub", "/hand/estop", "std_msgs/msg/Bool", "{data: true}", "--once")
    out, err = echo.communicate(timeout=30)
    assert pub.returncode == 0, pub.stderr
    assert echo.returncode == 0, err
    assert out.strip() == "data: true\n---"


def test_echo_discovers_type_and_prints_csv(talker):
    result = hand("topic", "echo", "/hand/joint_states", "--once", "--csv")
    assert result.returncode == 0, result.stderr
    # header (sec, nanosec, frame_id), names, positions; empty velocity/effort add nothing
    assert result.stdout.strip() == "0,0,,index_mcp,index_pip,0.5,0.25", result.stdout + result.stderr


def test_echo_once_prints_one_message_of_a_batch(rt_node):
    # Five latched messages reach a late subscriber together, in one take: --once still
    # means one (a loaded machine batches live messages the same way).
    qos = rt.QoSProfile(depth=5, reliability=rt.ReliabilityPolicy.RELIABLE,
                        durability=rt.DurabilityPolicy.TRANSIENT_LOCAL)
    pub = rt_node.create_publisher(rt.msg_type("std_msgs/msg/Int32"), "/hand/test_batch", qos)
    for k in range(5):
        pub.publish(rt.msg_type("std_msgs/msg/Int32")(data=k))
    result = hand("topic", "echo", "/hand/test_batch", "std_msgs/msg/Int32", "--once",
                  "--qos-durability", "transient_local", "--qos-depth", "5")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "data: 0\n---", result.stdout


def test_list_with_types_and_info(talker):
    listed = hand("topic", "list", "-t")
    assert "/hand/joint_states [sensor_msgs/msg/JointState]" in listed.stdout.splitlines()
    info = hand("topic", "info", "/hand/joint_states", "-v")
    assert "Type: sensor_msgs/msg/JointState" in info.stdout
    assert "Publisher count: 1" in info.stdout and "Reliability: RELIABLE" in info.stdout


def test_hz_reports_rate_and_jitter(talker):
    result = hand("topic", "hz", "/hand/joint_states", "--duration", "3")
    assert result.returncode == 0, result.stderr
    rates = [float(line.split()[-1]) for line in result.stdout.splitlines()
             if line.startswith("average rate:")]
    assert rates and 35 < rates[-1] < 60  # the talker publishes at 50 Hz
    assert "std dev (jitter)" in result.stdout


def test_service_list_and_call(talker):
    listed = hand("service", "list", "-t")
    assert "/hand/sim/reset [std_srvs/srv/Trigger]" in listed.stdout.splitlines()
    result = hand("service", "call", "/hand/sim/pause", "std_srvs/srv/SetBool", "{data: true}")
    assert result.returncode == 0, result.stderr
    assert "success: true" in result.stdout and "message: paused=True" in result.stdout
    result = hand("service", "call", "/hand/sim/reset", "std_srvs/srv/Trigger")
    assert "message: reset to initial state" in result.stdout


def test_call_to_missing_service_times_out_cleanly():
    result = hand("service", "call", "/nobody", "std_srvs/srv/Trigger", "--timeout", "1")
    assert result.returncode == 1 and "not available" in result.stderr


@pytest.mark.parametrize("args, expected", [
    (("topic", "pub", "/x", "std_msgs/msg/Nope", "{}"), "unknown message type"),
    (("topic", "pub", "/x", "std_msgs/msg/Bool", "{data: [tru"), "malformed"),
    (("topic", "pub", "/x", "std_msgs/msg/Bool", "{data: 3}"), "is a bool"),
    (("topic", "echo", "/x", "nope"), "not a type name"),
    (("topic", "pub", "bad name!", "std_msgs/msg/Bool", "{}"), "invalid topic"),
    (("service", "call", "/x", "std_srvs/srv/Nope"), "unknown service type"),
])
def test_bad_input_is_one_line_exit_2(args, expected):
    result = hand(*args)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and expected in result.stderr


def test_echo_no_arr_summarises_arrays(talker):
    result = hand("topic", "echo", "/hand/joint_states", "--once", "--no-arr")
    assert result.returncode == 0, result.stderr
    assert "position: '<array type: float64, length: 2>'" in result.stdout
    assert "name: '<sequence length: 2>'" in result.stdout


def test_pub_takes_1e9_for_a_float64_as_ros2_topic_pub_does():
    # YAML 1.1 reads 1e9 (no dot) as a string; ros2 topic pub converts it with float()
    echo = subprocess.Popen([*HAND, "topic", "echo", "/hand/big", "std_msgs/msg/Float64",
                             "--once"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    time.sleep(0.5)
    pub = hand("topic", "pub", "/hand/big", "std_msgs/msg/Float64", "{data: 1e9}", "--once")
    out, err = echo.communicate(timeout=30)
    assert pub.returncode == 0, pub.stderr
    assert echo.returncode == 0, err
    assert float(out.split("data:")[1].split()[0]) == 1_000_000_000.0
    refused = hand("topic", "pub", "/hand/big", "std_msgs/msg/Float64", "{data: lots}",
                   "--once")
    assert refused.returncode == 2 and "is a float64" in refused.stderr
    # an integer field stays strict, as in ros2 (int('1e9') fails there too)
    refused = hand("topic", "pub", "/hand/big", "std_msgs/msg/Int64", "{data: 1e9}", "--once")
    assert refused.returncode == 2 and "is a int64" in refused.stderr


def test_echo_qos_durability_and_reliability_options(rt_node):
    import hand_runtime as rt
    String = rt.msg_type("std_msgs/msg/String")
    latched = rt_node.create_publisher(String, "/hand/kept", rt.qos_profile_latched)
    latched.publish(String(data="kept"))
    got = hand("topic", "echo", "/hand/kept", "std_msgs/msg/String", "--once",
               "--qos-durability", "transient_local", "--qos-reliability", "reliable",
               "--timeout", "10")
    assert got.returncode == 0 and "data: kept" in got.stdout, got.stderr
    # volatile: what the publisher kept is not for this reader (and nothing new comes)
    missed = hand("topic", "echo", "/hand/kept", "std_msgs/msg/String", "--once",
                  "--qos-durability", "volatile", "--timeout", "3")
    assert missed.returncode == 1 and "kept" not in missed.stdout
    bad = hand("topic", "echo", "/hand/kept", "--qos-durability", "sometimes")
    assert bad.returncode == 2 and "invalid choice" in bad.stderr

"""`hand topic`, `hand service` and `hand node` against real rclpy nodes in other processes."""

import subprocess
import sys
import time
from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int32, String

from hand_runtime.estop import LATCHED
from hand_runtime.testing import NodeProcess, spin_until

NODE = str(Path(__file__).with_name("talker_service_node.py"))
HAND = [sys.executable, "-m", "hand_bringup"]


def hand(*args, timeout=30):
    return subprocess.run([*HAND, *args], capture_output=True, text=True, timeout=timeout)


def hand_in_background(*args):
    return subprocess.Popen([*HAND, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


@pytest.fixture(scope="module")
def talker():
    with NodeProcess([sys.executable, NODE]) as proc:
        yield proc


def test_pub_once_reaches_echo_once():
    """A one-shot publish from one `hand` process is printed by another's echo --once."""
    echo = hand_in_background("topic", "echo", "/hand/estop", "std_msgs/msg/Bool", "--once")
    pub = hand("topic", "pub", "/hand/estop", "std_msgs/msg/Bool", "{data: true}", "--once")
    out, err = echo.communicate(timeout=30)
    assert pub.returncode == 0, pub.stderr
    assert echo.returncode == 0, err
    assert out.strip() == "data: true\n---"


def test_pub_once_waits_for_a_subscriber_that_matches_late(rt_node):
    """pub --once started before any subscriber exists waits for it, and it gets the one
    message (no message is sent into an empty topic and lost)."""
    got = []
    pub = hand_in_background("topic", "pub", "/hand/late", "std_msgs/msg/String",
                             "{data: late}", "--once")
    assert spin_until(rt_node, lambda: rt_node.count_publishers("/hand/late") > 0, 30)
    time.sleep(1.0)  # the publisher is up and has nobody to send to: it must wait
    assert pub.poll() is None, pub.communicate()
    rt_node.create_subscription(String, "/hand/late", got.append, 10)
    assert spin_until(rt_node, lambda: pub.poll() is not None, 30), "pub never finished"
    spin_until(rt_node, lambda: False, 0.5)  # anything more would be a repeat
    out, err = pub.communicate()
    assert pub.returncode == 0, err
    assert [m.data for m in got] == ["late"]
    assert "Waiting for at least 1 matching subscription(s)..." in out


def test_pub_once_reaches_every_subscriber_that_was_there_first(rt_node):
    """Two subscribers in two other processes, both running before the publisher starts
    (as a recorder is): a one-shot message reaches both, not just the first matched."""
    got = []
    rt_node.create_subscription(String, "/hand/upfront", got.append, 10)
    with NodeProcess([*HAND, "topic", "echo", "/hand/upfront", "std_msgs/msg/String"]) as echo:
        assert spin_until(rt_node, lambda: rt_node.count_subscribers("/hand/upfront") >= 2, 30)
        pub = hand_in_background("topic", "pub", "/hand/upfront", "std_msgs/msg/String",
                                 "{data: both}", "--once")
        assert spin_until(rt_node, lambda: pub.poll() is not None, 30)
        assert spin_until(rt_node, lambda: "data: both" in echo.output, 10), \
            (echo.output, pub.communicate())
    spin_until(rt_node, lambda: False, 0.3)
    assert pub.returncode == 0, pub.communicate()
    assert [m.data for m in got] == ["both"] and echo.output.count("data: both") == 1


def test_pub_times_and_rate_send_that_many(rt_node):
    """--times N at -r 20 sends exactly N messages and exits 0."""
    got = []
    rt_node.create_subscription(Int32, "/hand/counted", got.append, 50)
    pub = hand_in_background("topic", "pub", "/hand/counted", "std_msgs/msg/Int32",
                             "{data: 7}", "--times", "5", "-r", "20")
    assert spin_until(rt_node, lambda: pub.poll() is not None, 30)
    spin_until(rt_node, lambda: len(got) >= 5, 2.0)
    assert pub.returncode == 0, pub.communicate()
    assert [m.data for m in got] == [7] * 5


def test_echo_discovers_type_and_prints_csv(talker):
    """echo without a type takes it from discovery; --csv prints every leaf in order."""
    result = hand("topic", "echo", "/hand/joint_states", "--once", "--csv")
    assert result.returncode == 0, result.stderr
    # header (sec, nanosec, frame_id), names, positions; empty velocity/effort add nothing
    assert result.stdout.strip() == "0,0,,index_mcp,index_pip,0.5,0.25", result.stdout + result.stderr


def test_echo_field_prints_only_that_field(talker):
    """--field selects a field (or a sub-field with dots), as ros2 topic echo --field."""
    result = hand("topic", "echo", "/hand/joint_states", "--once", "--field", "position")
    assert result.returncode == 0, result.stderr
    assert result.stdout == "- 0.5\n- 0.25\n---\n"
    result = hand("topic", "echo", "/hand/joint_states", "--once", "--field",
                  "header.frame_id", "--csv")
    assert result.returncode == 0 and result.stdout == "\n", result.stdout
    bad = hand("topic", "echo", "/hand/joint_states", "sensor_msgs/msg/JointState",
               "--field", "header.nope")
    assert bad.returncode == 2 and "invalid field 'header.nope'" in bad.stderr


def test_echo_once_prints_one_message_of_a_batch(rt_node):
    """Five latched messages arriving in one take still make --once print one."""
    qos = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = rt_node.create_publisher(Int32, "/hand/test_batch", qos)
    for k in range(5):
        pub.publish(Int32(data=k))
    result = hand("topic", "echo", "/hand/test_batch", "std_msgs/msg/Int32", "--once",
                  "--qos-durability", "transient_local", "--qos-depth", "5")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "data: 0\n---", result.stdout


def test_list_with_types_and_info(talker):
    """list -t (waiting all of --spin-time, as ros2cli) shows the talker's topic with its
    type; info -v its publisher's node and QoS, as ros2 topic info -v prints them."""
    listed = hand("topic", "list", "-t", "--spin-time", "4")
    assert "/hand/joint_states [sensor_msgs/msg/JointState]" in listed.stdout.splitlines()
    info = hand("topic", "info", "/hand/joint_states", "-v")
    assert info.stdout.startswith("Type: sensor_msgs/msg/JointState\n\nPublisher count: 1\n")
    assert "Node name: talker_service\n" in info.stdout
    assert "Endpoint type: PUBLISHER" in info.stdout and "Reliability: RELIABLE" in info.stdout
    missing = hand("topic", "info", "/hand/nobody_here", "--spin-time", "1")
    assert missing.returncode == 1 and "Unknown topic '/hand/nobody_here'" in missing.stderr


def test_hz_reports_rate_and_jitter(talker):
    """hz measures the talker's 50 Hz (a wide band: this is the tool, not a benchmark)."""
    result = hand("topic", "hz", "/hand/joint_states", "--duration", "3")
    assert result.returncode == 0, result.stderr
    rates = [float(line.split()[-1]) for line in result.stdout.splitlines()
             if line.startswith("average rate:")]
    assert rates and 25 < rates[-1] < 75
    assert "std dev (jitter)" in result.stdout


def test_service_list_type_and_call(talker):
    """service list -t, type and call reach the talker's services."""
    listed = hand("service", "list", "-t", "--spin-time", "4")
    assert "/hand/sim/reset [std_srvs/srv/Trigger]" in listed.stdout.splitlines()
    assert hand("service", "type", "/hand/sim/pause").stdout == "std_srvs/srv/SetBool\n"
    result = hand("service", "call", "/hand/sim/pause", "std_srvs/srv/SetBool", "{data: true}")
    assert result.returncode == 0, result.stderr
    assert "success: true" in result.stdout and "message: paused=True" in result.stdout
    result = hand("service", "call", "/hand/sim/reset", "std_srvs/srv/Trigger")
    assert "message: reset to initial state" in result.stdout
    assert hand("service", "type", "/nobody", "--spin-time", "1").returncode == 1


def test_node_list_and_info(talker):
    """node list shows the talker; node info its topics and services as ros2 node info."""
    assert "/talker_service" in hand("node", "list", "--spin-time", "4").stdout.splitlines()
    info = hand("node", "info", "/talker_service")
    assert info.returncode == 0, info.stderr
    lines = info.stdout.splitlines()
    assert lines[0] == "/talker_service"
    subscribers = lines[lines.index("  Subscribers:") + 1:lines.index("  Publishers:")]
    assert "    /hand/talker/say: std_msgs/msg/String" in subscribers
    assert "    /hand/joint_states: sensor_msgs/msg/JointState" in lines
    assert "    /hand/sim/reset: std_srvs/srv/Trigger" in lines
    assert "  Action Servers:" in lines
    missing = hand("node", "info", "/nobody", "--spin-time", "1")
    assert missing.returncode == 1 and "Unable to find node '/nobody'" in missing.stderr


def test_call_to_missing_service_times_out_cleanly():
    """A service nobody serves: exit 1 with one line, after --timeout."""
    result = hand("service", "call", "/nobody", "std_srvs/srv/Trigger", "--timeout", "1")
    assert result.returncode == 1 and "not available" in result.stderr


@pytest.mark.parametrize("args, expected", [
    (("topic", "pub", "/x", "std_msgs/msg/Nope", "{}"), "unknown message type"),
    (("topic", "pub", "/x", "std_msgs/msg/Bool", "{data: [tru"), "malformed"),
    (("topic", "pub", "/x", "std_msgs/msg/Bool", "{data: 3}"), "is a bool"),
    (("topic", "echo", "/x", "nope"), "not a type name"),
    (("topic", "pub", "bad name!", "std_msgs/msg/Bool", "{}"), "invalid topic name"),
    (("topic", "echo", "/a//b", "std_msgs/msg/Bool"), "invalid topic name '/a//b'"),
    (("service", "call", "/x", "std_srvs/srv/Nope"), "unknown service type"),
    (("service", "call", "/x", "std_srvs/srv/SetBool", "{dat: 1}"), "has no field 'dat'"),
    (("service", "call", "/x", "std_srvs/srv/SetBool", "[1]"), "must be a mapping"),
])
def test_bad_input_is_one_line_exit_2(args, expected):
    """Mistakes are refused before joining DDS: exit 2, one line saying what is wrong."""
    result = hand(*args)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and expected in result.stderr


def test_echo_no_arr_summarises_arrays(talker):
    """--no-arr prints the lengths of arrays and sequences instead of their contents."""
    result = hand("topic", "echo", "/hand/joint_states", "--once", "--no-arr")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    position = next(line for line in lines if line.startswith("position: "))
    assert position.endswith("length: 2>'") and "0.5" not in result.stdout, result.stdout
    assert next(line for line in lines if line.startswith("name: ")).endswith("length: 2>'")


def test_pub_takes_1e9_for_a_float64_as_ros2_topic_pub_does():
    """YAML's 1e9 (a string to YAML 1.1) is a float64 as ros2 topic pub takes it; an
    integer field stays strict."""
    echo = hand_in_background("topic", "echo", "/hand/big", "std_msgs/msg/Float64", "--once")
    pub = hand("topic", "pub", "/hand/big", "std_msgs/msg/Float64", "{data: 1e9}", "--once")
    out, err = echo.communicate(timeout=30)
    assert pub.returncode == 0, pub.stderr
    assert echo.returncode == 0, err
    assert float(out.split("data:")[1].split()[0]) == 1_000_000_000.0
    refused = hand("topic", "pub", "/hand/big", "std_msgs/msg/Float64", "{data: lots}",
                   "--once")
    assert refused.returncode == 2 and "is a double" in refused.stderr
    refused = hand("topic", "pub", "/hand/big", "std_msgs/msg/Int64", "{data: 1e9}", "--once")
    assert refused.returncode == 2 and "is a int64" in refused.stderr


def test_echo_qos_durability_and_reliability_options(rt_node):
    """--qos-durability transient_local gets what a latched publisher kept; volatile not."""
    latched = rt_node.create_publisher(String, "/hand/kept", LATCHED)
    latched.publish(String(data="kept"))
    got = hand("topic", "echo", "/hand/kept", "std_msgs/msg/String", "--once",
               "--qos-durability", "transient_local", "--qos-reliability", "reliable",
               "--timeout", "10")
    assert got.returncode == 0 and "data: kept" in got.stdout, got.stderr
    missed = hand("topic", "echo", "/hand/kept", "std_msgs/msg/String", "--once",
                  "--qos-durability", "volatile", "--timeout", "3")
    assert missed.returncode == 1 and "kept" not in missed.stdout
    bad = hand("topic", "echo", "/hand/kept", "--qos-durability", "sometimes")
    assert bad.returncode == 2 and "invalid choice" in bad.stderr


@pytest.mark.parametrize("publisher_first", [True, False])
def test_echo_adapts_to_a_best_effort_publisher(rt_node, publisher_first):
    """With the type given, echo reads a best-effort publisher best effort (a reliable
    reader would never match it), also one that appears after echo has subscribed."""
    from rclpy.qos import qos_profile_sensor_data

    def publisher():
        return rt_node.create_publisher(String, "/hand/lossy", qos_profile_sensor_data)

    pub = publisher() if publisher_first else None
    echo = hand_in_background("topic", "echo", "/hand/lossy", "std_msgs/msg/String", "--once")
    if pub is None:  # echo has subscribed (reliable, nobody to adapt to) before it appears
        assert spin_until(rt_node, lambda: rt_node.count_subscribers("/hand/lossy") > 0, 30)
        pub = publisher()
    assert spin_until(rt_node, lambda: pub.publish(String(data="x")) or echo.poll() is not None,
                      30)
    out, err = echo.communicate()
    assert echo.returncode == 0 and out == "data: x\n---\n", err


@pytest.mark.parametrize("signum, code", [(2, 130), (15, 143)])
def test_a_stop_signal_ends_echo_quietly(rt_node, signum, code):
    """SIGINT or SIGTERM ends a waiting echo with 128 + signal and no traceback."""
    echo = hand_in_background("topic", "echo", "/hand/quiet", "std_msgs/msg/String")
    # subscribed: the signal lands inside rclpy's spin
    assert spin_until(rt_node, lambda: rt_node.count_subscribers("/hand/quiet") > 0, 30)
    echo.send_signal(signum)
    out, err = echo.communicate(timeout=20)
    assert echo.returncode == code and "Traceback" not in err, err

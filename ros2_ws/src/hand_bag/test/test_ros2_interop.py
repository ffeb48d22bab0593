"""Against a real ROS 2 Jazzy (rosbag2 with its MCAP plugin, Cyclone DDS), the peer that
hand_runtime.testing.require_ros2 finds: `ros2 bag info` / `ros2 bag play` read our bags
(a killed recording too), our schemas are the ones rosbag2 builds from the same interface
files, bags from `ros2 bag record` play through our player, and a one-shot
`ros2 topic pub --once` is recorded. Skipped with the reason where no Jazzy is available,
a failure with HAND_REQUIRE_ROS2=1 (CI)."""

import json
import subprocess
import sys
import time

import pytest
from rclpy.qos import QoSProfile
from rclpy.service_introspection import ServiceIntrospectionState
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from bag_helpers import decoded, node_process, wait_for_output, write_bag
from hand_bag import schemas
from hand_bag.bag_reader import BagReader
from hand_bag.hand_topics import KNOWN_TOPICS
from hand_runtime.testing import NodeProcess, call_service, require_ros2, spin_until

JS = "sensor_msgs/msg/JointState"


@pytest.fixture(scope="module")
def ros2_env():
    return require_ros2()


def ros2(env, args, tmp_path, timeout=60, background=False):
    """`ros2 <args>` in the Jazzy environment with a ROS_HOME (logs) of the test's own."""
    env = {**env, "ROS_HOME": str(tmp_path / "ros_home")}
    if background:  # a NodeProcess: SIGINT stops it when the block ends
        return NodeProcess(["ros2", *args], env)
    return subprocess.run(["ros2", *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_interop_ros2_bag_info_accepts_our_bag(ros2_env, tmp_path):
    """`ros2 bag info` reads our bag directory: counts and types."""
    write_bag(tmp_path / "ours", n=40)
    proc = ros2(ros2_env, ["bag", "info", str(tmp_path / "ours")], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Messages:          80" in proc.stdout
    assert "Topic: /hand/joint_states | Type: sensor_msgs/msg/JointState | Count: 40" \
        in proc.stdout


def test_interop_ros2_bag_play_plays_our_bag(ros2_env, rt_node, tmp_path):
    """`ros2 bag play` plays our bag onto our rclpy subscriber, every message as written."""
    written = write_bag(tmp_path / "ours", n=40, period_ns=10_000_000)
    got = []
    rt_node.create_subscription(JointState, "/hand/joint_states", lambda d: got.append(bytes(d)),
                                QoSProfile(depth=100), raw=True)
    with ros2(ros2_env, ["bag", "play", str(tmp_path / "ours"), "--delay", "3"], tmp_path,
              background=True) as p:
        assert spin_until(rt_node, lambda: len(got) >= 40, 40), p.output
    assert [decoded(d, JS) for d in got] == \
        [decoded(d, JS) for _, d in written["/hand/joint_states"]]


def test_interop_our_schemas_are_rosbag2s(ros2_env, tmp_path):
    """rosbag2's own definition source, on our interface files, gives exactly our schemas."""
    types = sorted({t for t, _latched in KNOWN_TOPICS.values()} | {
        "std_msgs/msg/String", "rcl_interfaces/msg/Log", "test_msgs/msg/Empty",
        "test_msgs/msg/WStrings"})
    script = ("import json, sys, rosbag2_py\n"
              "source = rosbag2_py.LocalMessageDefinitionSource()\n"
              "out = {}\n"
              "for t in sys.argv[1:]:\n"
              "    d = source.get_full_text(t)\n"
              "    out[t] = [d.encoding, d.encoded_message_definition]\n"
              "print(json.dumps(out))\n")
    env = {**ros2_env, "AMENT_PREFIX_PATH": sys.prefix}  # our interface files, theirs code
    proc = subprocess.run(["python3", "-c", script, *types], env=env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    theirs = json.loads(proc.stdout.strip().splitlines()[-1])
    for name in types:
        assert schemas.message_definition(name) == tuple(theirs[name]), name


def test_interop_ros2_bag_reads_a_killed_recording(ros2_env, rt_node, tmp_path):
    """`ros2 bag info` and `ros2 bag play` read a recording killed with SIGKILL."""
    pub = rt_node.create_publisher(JointState, "/hand/joint_states", 100)
    bag = tmp_path / "killed"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "/hand/joint_states",
                      "--flush-period", "0.2", "--progress-period", "0") as rec:
        assert spin_until(rt_node, lambda: pub.get_subscription_count() >= 1, 30), rec.output
        for i in range(200):
            pub.publish(JointState(name=[f"j{i}"]))
            spin_until(rt_node, lambda: False, 0.005)
        spin_until(rt_node, lambda: False, 1.0)  # several flushes
        rec.proc.kill()
        rec.proc.wait()
    rt_node.destroy_publisher(pub)
    assert not BagReader(bag).complete
    info = ros2(ros2_env, ["bag", "info", str(bag)], tmp_path)
    assert info.returncode == 0, info.stderr
    assert "Topic: /hand/joint_states | Type: sensor_msgs/msg/JointState | Count: 200" \
        in info.stdout, info.stdout
    got = []
    rt_node.create_subscription(JointState, "/hand/joint_states",
                                lambda d: got.append(bytes(d)), QoSProfile(depth=1000),
                                raw=True)
    with ros2(ros2_env, ["bag", "play", str(bag), "--delay", "3"], tmp_path,
              background=True) as p:
        assert spin_until(rt_node, lambda: len(got) >= 200, 40), p.output
    assert [list(decoded(d, JS).name) for d in got] == [[f"j{i}"] for i in range(200)]


def test_interop_ros2_bag_info_sees_our_service_events(ros2_env, rt_node, tmp_path):
    """Service events we record are a service to `ros2 bag info`, with their count."""
    bag = tmp_path / "events"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "--progress-period", "0",
                      "-e", "_service_event$") as rec:
        assert wait_for_output(rec, "recording to", 30), rec.output
        srv = rt_node.create_service(Trigger, "/hand/probe/reset",
                                     lambda _req, resp: Trigger.Response(success=True))
        client = rt_node.create_client(Trigger, "/hand/probe/reset")
        for end in (srv, client):
            end.configure_introspection(rt_node.get_clock(), QoSProfile(depth=10),
                                        ServiceIntrospectionState.CONTENTS)
        assert wait_for_output(rec, "recording /hand/probe/reset/_service_event", 30), \
            rec.output
        spin_until(rt_node, lambda: False, 1.0)
        for _ in range(2):
            assert call_service(rt_node, client, Trigger.Request(), 10).success
        spin_until(rt_node, lambda: False, 1.0)
        assert rec.stop() == 0, rec.output
    info = ros2(ros2_env, ["bag", "info", str(bag)], tmp_path)
    assert info.returncode == 0, info.stderr
    assert "Service: /hand/probe/reset | Type: std_srvs/srv/Trigger | Event Count: 8" \
        in info.stdout, info.stdout


def test_interop_one_shot_ros2_topic_pub_is_recorded(ros2_env, tmp_path):
    """A Jazzy `ros2 topic pub --once` of /hand/joint_targets is in the bag."""
    bag = tmp_path / "one_shot"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "--discovery-period", "60",
                      "--progress-period", "0") as rec:
        assert wait_for_output(rec, "recording to", 30), rec.output
        time.sleep(1.0)
        pub = ros2(ros2_env, ["topic", "pub", "--once", "-w", "1", "/hand/joint_targets",
                              "trajectory_msgs/msg/JointTrajectory",
                              "{joint_names: [index_mcp], points: [{positions: [0.7]}]}"],
                   tmp_path, timeout=60)
        assert pub.returncode == 0, pub.stdout + pub.stderr
        time.sleep(1.0)
        assert rec.stop() == 0, rec.output
    msgs = [decoded(m.data, m.type) for m in BagReader(bag).messages({"/hand/joint_targets"})]
    assert [(list(m.joint_names), list(m.points[0].positions)) for m in msgs] == \
        [(["index_mcp"], [0.7])], rec.output


def test_interop_our_player_plays_a_bag_from_ros2_bag_record(ros2_env, rt_node, tmp_path):
    """A bag `ros2 bag record -s mcap` just wrote plays through our player."""
    bag = tmp_path / "theirs"
    talker = ros2(ros2_env, ["topic", "pub", "-r", "20", "-t", "200", "/interop_chatter",
                             "std_msgs/msg/String", "{data: from jazzy}"], tmp_path,
                  background=True)
    with talker:
        proc = subprocess.run(["timeout", "-s", "INT", "8", "ros2", "bag", "record", "-s",
                               "mcap", "--topics", "/interop_chatter", "-o", str(bag)],
                              env={**ros2_env, "ROS_HOME": str(tmp_path / "ros_home")},
                              capture_output=True, text=True, timeout=60)
    assert (bag / "metadata.yaml").is_file(), proc.stdout + proc.stderr
    reader = BagReader(bag)
    recorded = [m.data for m in reader.messages()]
    assert len(recorded) > 10 and reader.topics["/interop_chatter"].schema_encoding == "ros2msg"
    got = []
    rt_node.create_subscription(String, "/interop_chatter", lambda d: got.append(bytes(d)),
                                QoSProfile(depth=1000), raw=True)
    with node_process("hand_bag.player_node", str(bag), "--rate", "4",
                      "--wait-for-subscribers", "20") as player:
        assert spin_until(rt_node, lambda: len(got) >= len(recorded), 60), player.output
    assert [decoded(d, "std_msgs/msg/String").data for d in got] == \
        ["from jazzy"] * len(recorded)


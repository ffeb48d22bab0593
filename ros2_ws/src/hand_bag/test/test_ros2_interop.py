"""Against a real ROS 2 Jazzy (rosbag2 with the MCAP plugin), when one is available:
`ros2 bag info` / `ros2 bag play` accept our bags, and bags from `ros2 bag record -s mcap`
play through our player. The Jazzy environment (and the test session's DDS discovery tag,
without which its processes never see ours) comes from hand_runtime.testing.require_ros2:
skipped with the reason where no Jazzy is available, a failure with HAND_REQUIRE_ROS2=1."""

import subprocess
import sys

import pytest

import hand_runtime as rt
from bag_helpers import write_bag
from hand_bag.bag_reader import BagReader
from hand_runtime import messages
from hand_runtime.testing import NodeProcess, require_ros2, spin_until

# The Jazzy build's rclpy and ros2cli are CPython 3.11 extensions.
pytestmark = pytest.mark.skipif(sys.version_info[:2] != (3, 11),
                                reason="the ROS 2 Jazzy build needs CPython 3.11")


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


def test_ros2_bag_info_accepts_our_bag(ros2_env, tmp_path):
    write_bag(tmp_path / "ours", n=40)
    proc = ros2(ros2_env, ["bag", "info", str(tmp_path / "ours")], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Messages:          80" in proc.stdout
    assert "Topic: /hand/joint_states | Type: sensor_msgs/msg/JointState | Count: 40" \
        in proc.stdout


def test_ros2_bag_play_plays_our_bag(ros2_env, rt_node, tmp_path):
    written = write_bag(tmp_path / "ours", n=40, period_ns=10_000_000)
    got = []
    rt_node.create_subscription(rt.msg_type("sensor_msgs/msg/JointState"),
                                "/hand/joint_states", lambda d: got.append(bytes(d)),
                                rt.QoSProfile(depth=100), raw=True)
    with ros2(ros2_env, ["bag", "play", str(tmp_path / "ours"), "--delay", "3"], tmp_path,
              background=True) as p:
        assert spin_until(rt_node, lambda: len(got) >= 40, 40), p.output
    sent = [d for _, d in written["/hand/joint_states"]]
    canon = [messages.serialize(messages.deserialize(d, "sensor_msgs/msg/JointState"))
             for d in got]
    assert canon == sent


def test_our_player_plays_a_bag_from_ros2_bag_record(ros2_env, rt_node, tmp_path):
    bag = tmp_path / "theirs"
    talker = ros2(ros2_env, ["topic", "pub", "-r", "20", "-t", "200", "/interop_chatter",
                             "std_msgs/msg/String", "{data: from jazzy}"], tmp_path,
                  background=True)
    with talker:
        proc = subprocess.run(["timeout", "-s", "INT", "8", "ros2", "bag", "record", "-s", "mcap",
                               "/interop_chatter", "-o", str(bag)],
                              env={**ros2_env, "ROS_HOME": str(tmp_path / "ros_home")},
                              capture_output=True, text=True, timeout=60)
    assert (bag / "metadata.yaml").is_file(), proc.stdout + proc.stderr
    reader = BagReader(bag)
    recorded = [m.data for m in reader.messages()]
    assert len(recorded) > 10 and reader.topics["/interop_chatter"].schema_encoding == "ros2msg"
    got = []
    rt_node.create_subscription(rt.msg_type("std_msgs/msg/String"), "/interop_chatter",
                                lambda d: got.append(bytes(d)), rt.QoSProfile(depth=1000),
                                raw=True)
    with NodeProcess([sys.executable, "-m", "hand_bag.player_node", str(bag), "--rate", "4",
                      "--wait-for-subscribers", "20"]) as player:
        assert spin_until(rt_node, lambda: len(got) >= len(recorded), 60), player.output
    assert [messages.deserialize(d, "std_msgs/msg/String").data for d in got] == \
        ["from jazzy"] * len(recorded)
    assert got == recorded  # both sides are Cyclone: the very bytes rosbag2 stored

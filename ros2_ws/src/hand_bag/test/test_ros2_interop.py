"""Against a real ROS 2 Jazzy (rosbag2 with the MCAP plugin), when one is available:
`ros2 bag info` / `ros2 bag play` accept our bags, and bags from `ros2 bag record -s mcap`
play through our player. Set HAND_ROS2_JAZZY to the folder with its activate.sh."""

import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

import hand_runtime as rt
from bag_helpers import REPO, write_bag
from hand_bag.bag_reader import BagReader
from hand_runtime import messages
from hand_runtime.testing import NodeProcess, spin_until

JAZZY = Path(os.environ.get("HAND_ROS2_JAZZY", REPO.parent / "shared" / "ros2-jazzy"))
ACTIVATE = JAZZY / "activate.sh"


def _skip_reason():
    if not ACTIVATE.is_file():
        return f"no ROS 2 Jazzy at {JAZZY} (set HAND_ROS2_JAZZY)"
    if sys.version_info[:2] != (3, 11):
        return "the ROS 2 Jazzy build needs CPython 3.11"
    missing = subprocess.run([sys.executable, "-c", "import lark, catkin_pkg, psutil"],
                             capture_output=True).returncode
    if missing:
        return "the ROS 2 Jazzy tools' Python packages are not installed (lark, catkin-pkg, ...)"
    return None


pytestmark = pytest.mark.skipif(_skip_reason() is not None, reason=_skip_reason() or "")


def ros2(command, tmp_path, timeout=60, background=False):
    """Run a ros2 command line with Jazzy sourced in a child shell (our interpreter first
    on PATH, our test's ROS_DOMAIN_ID, its own ROS_HOME)."""
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}",
           "ROS_HOME": str(tmp_path / "ros_home")}
    script = f"source {shlex.quote(str(ACTIVATE))} >/dev/null && exec {command}"
    if background:  # exec: the ros2 process itself gets the SIGINT that stops it
        return NodeProcess(["bash", "-c", script], env)
    return subprocess.run(["bash", "-c", script], env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_ros2_bag_info_accepts_our_bag(tmp_path):
    write_bag(tmp_path / "ours", n=40)
    proc = ros2(f"ros2 bag info {tmp_path / 'ours'}", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Messages:          80" in proc.stdout
    assert "Topic: /hand/joint_states | Type: sensor_msgs/msg/JointState | Count: 40" \
        in proc.stdout


def test_ros2_bag_play_plays_our_bag(rt_node, tmp_path):
    written = write_bag(tmp_path / "ours", n=40, period_ns=10_000_000)
    got = []
    rt_node.create_subscription(rt.msg_type("sensor_msgs/msg/JointState"),
                                "/hand/joint_states", lambda d: got.append(bytes(d)),
                                rt.QoSProfile(depth=100), raw=True)
    with ros2(f"ros2 bag play {tmp_path / 'ours'} --delay 3", tmp_path, background=True) as p:
        assert spin_until(rt_node, lambda: len(got) >= 40, 40), p.output
    sent = [d for _, d in written["/hand/joint_states"]]
    canon = [messages.serialize(messages.deserialize(d, "sensor_msgs/msg/JointState"))
             for d in got]
    assert canon == sent


def test_our_player_plays_a_bag_from_ros2_bag_record(rt_node, tmp_path):
    bag = tmp_path / "theirs"
    talker = ros2("ros2 topic pub -r 20 -t 200 /interop_chatter std_msgs/msg/String "
                  "'{data: from jazzy}'", tmp_path, background=True)
    with talker:
        proc = ros2(f"timeout -s INT 8 ros2 bag record -s mcap /interop_chatter -o {bag}",
                    tmp_path, timeout=60)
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

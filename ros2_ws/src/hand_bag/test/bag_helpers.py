"""Shared by the hand_bag tests: real messages, bags written with them, processes."""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from functools import lru_cache
from pathlib import Path

from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from hand_bag import cli
from hand_bag.bag_writer import BagWriter
from hand_runtime.cli_errors import UsageError
from hand_runtime.testing import NodeProcess

FIXTURES = Path(__file__).resolve().parent / "fixtures"
ROSBAG2_BAGS = FIXTURES / "rosbag2"  # rosbag2's own test bags
JAZZY_BAGS = FIXTURES / "jazzy"  # written here by ROS 2 Jazzy's rosbag2
RELIABLE = {"history": "keep_last", "depth": 10, "reliability": "reliable",
            "durability": "volatile"}
JS = "sensor_msgs/msg/JointState"
WRENCH = "geometry_msgs/msg/WrenchStamped"


# rclpy's serialize_message leaves CDR padding bytes uninitialised: the same message
# serialises to different bytes from call to call. Each test message is made once.
@lru_cache(maxsize=None)
def joint_state(i: int) -> bytes:
    msg = JointState(name=["a", "b", "c"], position=[float(i), float(-i), 0.5 * i],
                     velocity=[1.0, 2.0, 3.0])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 4_000_000, 1_000_000_000)
    msg.header.frame_id = f"f{i}"
    return serialize_message(msg)


@lru_cache(maxsize=None)
def wrench(i: int) -> bytes:
    msg = WrenchStamped()
    msg.wrench.force.z = float(i)
    return serialize_message(msg)


def generated_class(type_name: str):
    """The generated class of a type, looked up here without hand_bag's help (None when
    it is not installed): a service event type `pkg/srv/Name_Event` is in `pkg.srv`."""
    package, kind, name = type_name.split("/")
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError):
        return None


def decoded(data: bytes, type_name: str):
    """What the bytes mean, to compare messages: the same message can serialise to other
    bytes (uninitialised CDR padding, DDS padding a payload it forwards)."""
    return deserialize_message(bytes(data), generated_class(type_name))


def write_bag(directory: Path, n: int = 200, period_ns: int = 4_000_000, **kwargs) -> dict:
    """A two-topic bag; returns {topic: [(log_time, data), ...]} of what was written."""
    writer = BagWriter(directory, **kwargs)
    writer.add_topic("/hand/joint_states", JS, [RELIABLE])
    writer.add_topic("/hand/index/tip_wrench", WRENCH, [RELIABLE])
    written: dict[str, list] = {"/hand/joint_states": [], "/hand/index/tip_wrench": []}
    t0 = 1_700_000_000_000_000_000
    for i in range(n):
        t = t0 + i * period_ns
        for topic, data in (("/hand/joint_states", joint_state(i)),
                            ("/hand/index/tip_wrench", wrench(i))):
            writer.write(topic, data, t, t - 1000)
            written[topic].append((t, data))
    writer.close()
    return written


def node_process(module: str, *args: str) -> NodeProcess:
    return NodeProcess([sys.executable, "-m", module, *args])


def wait_for_output(proc: NodeProcess, text: str, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if text in proc.output:
            return True
        if proc.proc.poll() is not None:
            return text in proc.output
        time.sleep(0.05)
    return False


class _HandParser(argparse.ArgumentParser):
    def error(self, message: str):
        raise UsageError(message)


def hand(argv: list[str]) -> int:
    """`hand <argv>` with hand_bag's `bag` command alone, its mistakes reported as `hand`
    reports them (``hand: error: ...``, exit 2). The `hand` command itself is
    hand_bringup's, a floor above: hand_bag's tests do not import it (hand_bringup's and
    the system tests run `hand bag` through it)."""
    parser = _HandParser(prog="hand")
    cli.register(parser.add_subparsers(dest="command", required=True))
    try:
        args = parser.parse_args(argv)
        return int(args.func(args))
    except UsageError as exc:
        print(f"hand: error: {exc}", file=sys.stderr)
        return 2

"""Shared by the hand_bag tests: real messages, bags written with them, processes."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from hand_bag.bag_writer import BagWriter
from hand_runtime import messages
from hand_runtime.testing import NodeProcess

REPO = Path(__file__).resolve().parents[4]
ROSBAG2_BAGS = REPO.parent / "shared" / "testdata" / "rosbag2"
RELIABLE = {"history": "keep_last", "depth": 10, "reliability": "reliable",
            "durability": "volatile"}
JS = "sensor_msgs/msg/JointState"
WRENCH = "geometry_msgs/msg/WrenchStamped"


def joint_state(i: int) -> bytes:
    msg = messages.msg_type(JS)(name=["a", "b", "c"], position=np.array([i, -i, 0.5 * i]),
                                velocity=np.array([1.0, 2.0, 3.0]))
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 4_000_000, 1_000_000_000)
    msg.header.frame_id = f"f{i}"
    return messages.serialize(msg)


def wrench(i: int) -> bytes:
    msg = messages.msg_type(WRENCH)()
    msg.wrench.force.z = float(i)
    return messages.serialize(msg)


def write_bag(directory: Path, n: int = 200, period_ns: int = 4_000_000, **kwargs) -> dict:
    """A two-topic bag; returns {topic: [(log_time, data), ...]} of what was written."""
    writer = BagWriter(directory, **kwargs)
    writer.add_topic("/hand/joint_states", JS, [RELIABLE], type_hash=messages.type_hash(JS))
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

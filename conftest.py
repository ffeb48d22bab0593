"""Session-wide test settings: DDS stays on loopback, in a domain of its own."""

import os
import random
import uuid

import pytest

# Each test session gets its own DDS domain so parallel sessions on one machine and
# leftover processes never cross-talk; discovery stays on loopback.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(100, 230)))
os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)  # the loopback profile decides
# Our nodes run on wheel rclpy (Fast DDS) with the workspace's loopback profile; a profile
# a developer exported for the network must not leak into tests.
os.environ.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
os.environ.pop("HAND_RMW", None)
from hand_runtime.loopback import apply_loopback_default  # noqa: E402

apply_loopback_default()
os.environ["ROS_PYTHON_CHECK_FIELDS"] = "1"
os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture
def rt_node():
    """An rclpy context and one node in the test process, shut down afterwards."""
    import rclpy

    rclpy.init(args=[])
    node = rclpy.create_node("test_probe")
    yield node
    node.destroy_node()
    rclpy.shutdown()

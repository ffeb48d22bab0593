"""Session-wide test settings: DDS stays on loopback, in a domain of its own."""

import os
import random

import pytest

# Each test session gets its own DDS domain so parallel sessions on one machine and
# leftover processes never cross-talk; discovery stays on loopback.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(100, 230)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("CYCLONEDDS_URI", None)
os.environ.setdefault("HAND_RMW", "dds")
os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture
def rt_node():
    """A DDS context and one node in the test process, shut down afterwards."""
    import hand_runtime as rt

    rt.init(args=[])
    node = rt.Node("test_probe")
    yield node
    node.destroy_node()
    rt.shutdown()

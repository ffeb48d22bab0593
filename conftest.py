"""Session-wide test settings: DDS stays on loopback, in a domain of its own."""

import fcntl
import os
import random

import pytest


def _claim_domain() -> int:
    """A DDS domain no other test session on this machine holds: a random id in 100..230
    whose lock file this process can lock (released when the session's process ends), so
    concurrent sessions never see each other's nodes."""
    ids = list(range(100, 231))
    random.SystemRandom().shuffle(ids)
    for domain in ids:
        handle = open(f"/tmp/hand-test-domain-{domain}.lock", "a")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _claim_domain.handle = handle  # held open for the whole session
        return domain
    raise RuntimeError("every test DDS domain 100..230 is held by another session")


# Each test session gets its own DDS domain so parallel sessions on one machine and
# leftover processes never cross-talk; discovery stays on loopback.
if "ROS_DOMAIN_ID" not in os.environ:
    os.environ["ROS_DOMAIN_ID"] = str(_claim_domain())
os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)  # the loopback profile decides
# Our nodes run on wheel rclpy (Fast DDS) with the workspace's loopback profile; a profile
# a developer exported for the network must not leak into tests.
os.environ.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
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

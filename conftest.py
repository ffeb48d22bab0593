"""Session-wide test settings: DDS stays on loopback, in a domain of its own."""

import os
import random
import uuid

import pytest

# Each test session gets its own DDS domain so parallel sessions on one machine and
# leftover processes never cross-talk; discovery stays on loopback.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(100, 230)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# A Cyclone discovery tag of this session's own, so sessions that drew the same domain
# (many run side by side on a dev machine) still never see each other; applied after our
# config as a user CYCLONEDDS_URI is, so it also selects interface lo itself. Child
# processes inherit it; a real ROS 2 peer gets the tag too (hand_runtime.testing).
os.environ.setdefault("HAND_TEST_DDS_TAG", f"hand_test_{uuid.uuid4().hex[:12]}")
os.environ["CYCLONEDDS_URI"] = (
    '<CycloneDDS><Domain Id="any"><General><Interfaces>'
    '<NetworkInterface name="lo" multicast="false"/></Interfaces></General>'
    f'<Discovery><Tag>{os.environ["HAND_TEST_DDS_TAG"]}</Tag></Discovery></Domain></CycloneDDS>')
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

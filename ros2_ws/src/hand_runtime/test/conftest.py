import pytest

import hand_runtime as rt


@pytest.fixture
def rt_node():
    """A DDS context and one node in the test process, shut down afterwards."""
    rt.init(args=[])
    node = rt.Node("test_probe")
    yield node
    node.destroy_node()
    rt.shutdown()

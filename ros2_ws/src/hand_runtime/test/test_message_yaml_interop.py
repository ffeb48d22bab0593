"""Our message YAML against real ROS 2's: rosidl_runtime_py.message_to_yaml, run in the
Jazzy peer's own environment on the same values, must print what `hand topic echo`
prints, with and without --no-arr (arrays, bounded and unbounded sequences, nested
messages, strings)."""

import json
import subprocess

import pytest
from sensor_msgs.msg import JointState
from test_msgs.msg import Arrays, BoundedSequences, UnboundedSequences

from hand_runtime.message_yaml import to_yaml
from hand_runtime.testing import require_ros2

PEER = """
import json, sys
from rosidl_runtime_py import message_to_yaml
from sensor_msgs.msg import JointState
from test_msgs.msg import Arrays, BoundedSequences, UnboundedSequences
out = {}
for key, msg in (("joint_state", JointState(name=["a", "b"], position=[0.5, -1.25])),
                 ("arrays", Arrays()), ("bounded", BoundedSequences(int32_values=[1, 2])),
                 ("unbounded", UnboundedSequences(string_values=["x"]))):
    for no_arr in (False, True):
        out[f"{key} {no_arr}"] = message_to_yaml(msg, no_arr=no_arr)
print(json.dumps(out))
"""

OURS = {"joint_state": JointState(name=["a", "b"], position=[0.5, -1.25]),
        "arrays": Arrays(), "bounded": BoundedSequences(int32_values=[1, 2]),
        "unbounded": UnboundedSequences(string_values=["x"])}


@pytest.fixture(scope="module")
def jazzy_yaml() -> dict[str, str]:
    env = require_ros2()
    done = subprocess.run(["python3", "-c", PEER], env=env, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


@pytest.mark.parametrize("no_arr", [False, True])
@pytest.mark.parametrize("key", sorted(OURS))
def test_yaml_is_rosidl_runtime_pys(jazzy_yaml, key, no_arr):
    assert to_yaml(OURS[key], no_arr) == jazzy_yaml[f"{key} {no_arr}"].rstrip()

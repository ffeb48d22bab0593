"""`hand param` against an rclpy node in another process, through its parameter services."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hand_runtime.testing import NodeProcess

NODE = str(Path(__file__).with_name("talker_service_node.py"))
TARGET = "/hand/talker_service"


def hand(*args):
    return subprocess.run([sys.executable, "-m", "hand_bringup", "param", *args],
                          capture_output=True, text=True, timeout=60)


@pytest.fixture(scope="module")
def talker():
    with NodeProcess([sys.executable, NODE, "--ros-args", "-r", "__ns:=/hand"]) as proc:
        yield proc


def test_list_get_set_describe(talker):
    """list, get, set and describe read and change the node's declared parameters."""
    listed = hand("list", TARGET).stdout.splitlines()
    assert {"  gain", "  limits.low", "  use_sim_time"} <= set(listed)
    assert listed == sorted(listed)  # as ros2 param list sorts them
    assert hand("get", TARGET, "use_sim_time").stdout.strip() == "Boolean value is: False"
    result = hand("set", TARGET, "gain", "2.5")
    assert result.returncode == 0 and result.stdout.strip() == "Set parameter successful"
    assert hand("get", TARGET, "gain").stdout.strip() == "Double value is: 2.5"
    described = hand("describe", TARGET, "gain").stdout
    assert described.splitlines()[:3] == ["Parameter name: gain", "  Type: double",
                                          "  Description: a double to get and set"]


def test_dump_is_a_params_file_with_nested_groups(talker):
    """dump prints a params file ({node: {ros__parameters: ...}}, dotted names nested)."""
    result = hand("dump", TARGET)
    assert result.returncode == 0, result.stderr
    dumped = yaml.safe_load(result.stdout)
    params = dumped[TARGET]["ros__parameters"]
    assert params["limits"] == {"low": -1} and params["use_sim_time"] is False
    assert isinstance(params["gain"], float)


def test_wrong_type_is_refused_and_reported(talker):
    """A value of another type is typed from its YAML as ros2 param set types it, and the
    node's refusal is printed with exit 1."""
    result = hand("set", TARGET, "use_sim_time", "3")
    assert result.returncode == 1
    assert result.stdout.startswith("Setting parameter failed: Wrong parameter type"), \
        result.stdout


def test_missing_node_and_parameter(talker):
    """An undeclared parameter is 'not set' (exit 1); a missing node, 'not found'."""
    result = hand("get", TARGET, "nope")
    assert (result.returncode, result.stdout.strip()) == (1, "Parameter not set.")
    result = hand("list", "/nobody", "--timeout", "1")
    assert result.returncode == 1 and "node '/nobody' not found" in result.stderr

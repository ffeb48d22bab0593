"""`hand param` against a node in another process, through its parameter services."""

import subprocess
import sys
import time
from pathlib import Path

import pytest

from hand_runtime.testing import NodeProcess

NODE = str(Path(__file__).with_name("talker_service_node.py"))


def hand(*args):
    return subprocess.run([sys.executable, "-m", "hand_bringup", "param", *args],
                          capture_output=True, text=True, timeout=60)


@pytest.fixture(scope="module")
def talker():
    with NodeProcess([sys.executable, NODE, "--ros-args", "-r", "__ns:=/hand"]) as proc:
        time.sleep(0.5)
        yield proc


def test_list_get_set_describe(talker):
    assert "  use_sim_time" in hand("list", "/hand/talker_service").stdout.splitlines()
    assert hand("get", "/hand/talker_service", "use_sim_time").stdout.strip() == \
        "Boolean value is: False"
    result = hand("set", "/hand/talker_service", "use_sim_time", "true")
    assert result.returncode == 0 and "successful" in result.stdout
    assert "True" in hand("get", "/hand/talker_service", "use_sim_time").stdout
    described = hand("describe", "/hand/talker_service", "use_sim_time").stdout
    assert "Type: bool" in described


def test_wrong_type_is_refused_and_reported(talker):
    result = hand("set", "/hand/talker_service", "use_sim_time", "3")
    assert result.returncode == 1 and "is bool, got integer" in result.stdout


def test_missing_node_and_parameter(talker):
    assert hand("get", "/hand/talker_service", "nope").stdout.strip() == "Parameter not set."
    result = hand("list", "/nobody", "--timeout", "1")
    assert result.returncode == 1 and "not found" in result.stderr

"""The `hand` tools and the sim with ROS 2 sourced (HAND_RMW=rclpy), against real `ros2`
peers. Skipped with one reason where no ROS 2 Jazzy is available (see
hand_runtime.testing.require_ros2); HAND_REQUIRE_ROS2=1 (CI) makes that a failure."""

import os
import subprocess
import sys

import pytest

from hand_runtime.testing import PARSE_WARNING, NodeProcess, require_ros2, wait_for


@pytest.fixture(scope="module")
def rclpy_env():
    return {**require_ros2(), "HAND_RMW": "rclpy"}


@pytest.fixture(scope="module")
def rclpy_sim(rclpy_env):
    with NodeProcess([sys.executable, "-m", "hand_sim.sim_node", "--ros-args",
                      "-p", "tf_rate:=0.0", "-p", "publish_rate:=50.0"], env=rclpy_env) as sim:
        yield sim
    assert PARSE_WARNING not in sim.output
    assert "Traceback" not in sim.output, sim.output


def _run(env, *argv, timeout=60):
    done = subprocess.run(list(argv), env=env, capture_output=True, text=True, timeout=timeout)
    out = done.stdout + done.stderr
    assert PARSE_WARNING not in out, out
    return done.returncode, out


HAND = os.path.join(os.path.dirname(sys.executable), "hand")  # the console script


def _hand(env, *args):
    return _run(env, HAND, *args)


def test_hand_param_service_and_echo_against_the_sim_on_rclpy(rclpy_env, rclpy_sim):
    rc, out = _hand(rclpy_env, "topic", "echo", "/hand/joint_states", "--once", "--no-arr")
    assert rc == 0 and "header:" in out and "position:" in out, out
    rc, out = _hand(rclpy_env, "param", "get", "/hand/hand_sim", "real_time_factor",
                    "--timeout", "20")
    assert rc == 0 and "Double value is: 1.0" in out, out
    rc, out = _hand(rclpy_env, "param", "set", "/hand/hand_sim", "real_time_factor", "0.5",
                    "--timeout", "20")
    assert rc == 0 and "Set parameter successful" in out, out
    rc, out = _run(rclpy_env, "ros2", "param", "get", "--no-daemon", "/hand/hand_sim",
                   "real_time_factor")
    assert rc == 0 and "Double value is: 0.5" in out, out
    rc, out = _hand(rclpy_env, "service", "call", "/hand/sim/reset", "std_srvs/srv/Trigger",
                    "--timeout", "20")
    assert rc == 0 and "success: true" in out, out


def test_read_only_sim_parameters_read_alike_on_hand_and_ros2(rclpy_env, rclpy_sim):
    # the sim on real rclpy: its start-only parameters are read-only descriptors, and
    # `hand param` says of them what `ros2 param` says
    for name, value in (("scene", "box"), ("physics_rate", "500.0")):
        rc, ours = _hand(rclpy_env, "param", "describe", "/hand/hand_sim", name,
                         "--timeout", "20")
        assert rc == 0, ours
        rc, theirs = _run(rclpy_env, "ros2", "param", "describe", "--no-daemon",
                          "/hand/hand_sim", name)
        assert rc == 0 and "Read only: true" in theirs, theirs
        assert ours.strip() == theirs.strip()
        rc, ours = _hand(rclpy_env, "param", "set", "/hand/hand_sim", name, value,
                         "--timeout", "20")
        _, theirs = _run(rclpy_env, "ros2", "param", "set", "--no-daemon",
                         "/hand/hand_sim", name, value)
        assert rc == 1  # ros2 exits 0 here; a script wants to know it failed
        assert ours.strip() == theirs.strip() == (
            f"Setting parameter failed: Trying to set a read-only parameter: {name}.")


def test_hand_topic_pub_reaches_ros2_topic_echo(rclpy_env):
    with NodeProcess(["ros2", "topic", "echo", "/cli_interop/flag", "std_msgs/msg/Bool",
                      "--once", "--no-daemon"], env=rclpy_env) as echo:
        rc, out = _hand(rclpy_env, "topic", "pub", "/cli_interop/flag", "std_msgs/msg/Bool",
                        "{data: true}", "--once")
        assert rc == 0, out
        assert wait_for(lambda: "data: true" in echo.output, 20), echo.output


def test_ros2_topic_pub_reaches_hand_topic_echo(rclpy_env):
    with NodeProcess([HAND, "topic", "echo",
                      "/cli_interop/text", "std_msgs/msg/String", "--once"],
                     env=rclpy_env) as echo:
        rc, out = _run(rclpy_env, "ros2", "topic", "pub", "/cli_interop/text",
                       "std_msgs/msg/String", "{data: hello}", "--once", "-w", "1")
        assert rc == 0, out
        assert wait_for(lambda: "data: hello" in echo.output, 20), echo.output

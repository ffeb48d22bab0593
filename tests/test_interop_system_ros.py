"""The system-ROS path: ros2_ws built by colcon under a real ROS 2 Jazzy and run with
`ros2 run`, so our nodes stand on that Jazzy's rclpy and RMW (rmw_cyclonedds_cpp), not on
the wheels. The real `ros2` CLI, on the same RMW, calls their services and reads and sets
their parameters (requests and replies do not cross RMW vendors: see test_interop_jazzy).
Skipped with the reason where no Jazzy is available (HAND_REQUIRE_ROS2=1 fails instead)."""

from __future__ import annotations

import subprocess

import pytest

from hand_runtime.testing import NodeProcess, wait_for

SIM = "/hand/hand_sim"
SPIN = ["--no-daemon", "--spin-time", "2"]  # discovery on loopback takes well under 1 s


def ros2(env: dict[str, str], *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def sim(ros2_env):
    with NodeProcess(["ros2", "run", "hand_sim", "sim_node", "--ros-args", "-p",
                      "tf_rate:=0.0"], env=ros2_env) as proc:
        assert wait_for(lambda: "simulating" in proc.output or proc.proc.poll() is not None,
                        60), proc.output
        assert proc.proc.poll() is None, proc.output
        yield proc
        code = proc.stop(timeout=30, group=True)  # Ctrl-C: `ros2 run` and the node get it
    assert "Traceback" not in proc.output, proc.output[-3000:]
    assert code == 0, f"`ros2 run` exited {code} on Ctrl-C:\n{proc.output[-3000:]}"


def test_ros2_run_sim_is_seen_by_ros2_node_and_topic(ros2_env, sim):
    """`ros2 node list` lists our sim, `ros2 topic echo --once` decodes its joint states."""
    listed = ros2(ros2_env, "node", "list", *SPIN)
    assert SIM in listed.stdout.split(), listed.stdout + listed.stderr
    echo = ros2(ros2_env, "topic", "echo", "--once", "--no-daemon",
                "/hand/joint_states", "sensor_msgs/msg/JointState")
    assert echo.returncode == 0 and "thumb_abd" in echo.stdout, echo.stdout + echo.stderr


def test_ros2_param_get_set_describe_on_our_sim(ros2_env, sim):
    """`ros2 param` reads, sets and describes a parameter of ours, and is refused a
    read-only one with rclpy's own reason."""
    got = ros2(ros2_env, "param", "get", SIM, "real_time_factor", *SPIN)
    assert "Double value is: 1.0" in got.stdout, got.stdout + got.stderr
    done = ros2(ros2_env, "param", "set", SIM, "real_time_factor", "0.5", *SPIN)
    assert "Set parameter successful" in done.stdout, done.stdout + done.stderr
    got = ros2(ros2_env, "param", "get", SIM, "real_time_factor", *SPIN)
    assert "Double value is: 0.5" in got.stdout, got.stdout + got.stderr
    refused = ros2(ros2_env, "param", "set", SIM, "preset", "human22", *SPIN)
    assert "Setting parameter failed" in refused.stdout + refused.stderr, refused.stdout
    described = ros2(ros2_env, "param", "describe", SIM, "preset", *SPIN)
    assert "Read only: true" in described.stdout, described.stdout + described.stderr


def test_ros2_service_call_pauses_our_sim(ros2_env, sim):
    """`ros2 service call` reaches the sim's pause service and its answer comes back."""
    done = ros2(ros2_env, "service", "call", "/hand/sim/pause", "std_srvs/srv/SetBool",
                "{data: true}")
    assert done.returncode == 0 and "success=True" in done.stdout, done.stdout + done.stderr
    done = ros2(ros2_env, "service", "call", "/hand/sim/pause", "std_srvs/srv/SetBool",
                "{data: false}")
    assert done.returncode == 0 and "success=True" in done.stdout, done.stdout + done.stderr

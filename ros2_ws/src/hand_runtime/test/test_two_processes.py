"""Two real processes exchange JointState, 640x480 Image and JointTrajectory over DDS."""

import sys
from pathlib import Path

import numpy as np
import pytest

import hand_runtime as rt
from hand_runtime.testing import NodeProcess, spin_until

RELAY = str(Path(__file__).with_name("relay_node.py"))


def _exchange(node, pub_topic, sub_topic, type_name, make_msg, timeout=15.0):
    cls = rt.msg_type(type_name)
    got = []
    node.create_subscription(cls, sub_topic, got.append, 10)
    pub = node.create_publisher(cls, pub_topic, 10)
    msg = make_msg(cls)

    def received():
        if not got:
            pub.publish(msg)  # repeat until discovery has matched both ends
        return bool(got)

    assert spin_until(node, received, timeout), f"nothing came back on {sub_topic}"
    return msg, got[0]


def test_params_remaps_namespace_between_processes(rt_node, tmp_path):
    params = tmp_path / "relay.yaml"
    params.write_text("/hand/relay1:\n  ros__parameters:\n    label: from_file\n")
    argv = [sys.executable, RELAY, "--ros-args", "-r", "__ns:=/hand", "-r", "__node:=relay1",
            "-p", "gain:=2.0", "--params-file", str(params),
            "-r", "in/image:=/camera/rgb/image_raw"]
    with NodeProcess(argv) as proc:
        sent, back = _exchange(
            rt_node, "/hand/in/joint_states", "/hand/out/joint_states",
            "sensor_msgs/msg/JointState",
            lambda c: c(name=[f"j{i}" for i in range(23)], position=np.arange(23.0)))
        assert back.name == sent.name
        np.testing.assert_allclose(back.position, 2.0 * np.arange(23.0))  # -p gain:=2.0
        assert back.header.frame_id == "from_file"  # --params-file for /hand/relay1

        image = np.random.default_rng(1).integers(0, 255, 640 * 480 * 3, dtype=np.uint8)
        sent, back = _exchange(
            rt_node, "/camera/rgb/image_raw", "/hand/out/image", "sensor_msgs/msg/Image",
            lambda c: c(height=480, width=640, encoding="rgb8", step=1920, data=image))
        assert (back.height, back.width, back.encoding) == (480, 640, "rgb8")
        np.testing.assert_array_equal(back.data, image)

        def trajectory(c):
            point = rt.msg_type("trajectory_msgs/msg/JointTrajectoryPoint")(
                positions=[0.1, 0.2], time_from_start=rt.msg_type(
                    "builtin_interfaces/msg/Duration")(sec=1, nanosec=5))
            return c(joint_names=["index_mcp", "index_pip"], points=[point])

        sent, back = _exchange(rt_node, "/hand/in/trajectory", "/hand/out/trajectory",
                               "trajectory_msgs/msg/JointTrajectory", trajectory)
        assert back.joint_names == ["index_mcp", "index_pip"]
        np.testing.assert_allclose(back.points[0].positions, [0.1, 0.2])
        assert back.points[0].time_from_start.nanosec == 5
    assert proc.proc.returncode == 0, proc.output


def test_node_help_lists_parameters_without_dds():
    with NodeProcess([sys.executable, RELAY, "--help"]) as proc:
        proc.proc.wait(timeout=30)
    assert "gain" in proc.output and "multiplies JointState positions" in proc.output


def test_bad_ros_args_exit_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("relay:\n  parameters: {gain: 1}\n")
    cases = {
        ("-r", "in/image"): "no ':='",
        ("--params-file", str(bad)): "ros__parameters",
        ("-p", "gain"): "no ':='",
        ("--log-level", "loud"): "log level",
    }
    for args, expected in cases.items():
        with NodeProcess([sys.executable, RELAY, "--ros-args", *args]) as proc:
            proc.proc.wait(timeout=30)
        assert proc.proc.returncode == 2, proc.output
        lines = proc.output.strip().splitlines()
        assert len(lines) == 1 and expected in lines[0], proc.output


@pytest.mark.parametrize("value, says", [("bogus", "HAND_RMW must be 'rclpy' or 'dds'"),
                                         ("rclpy", "rclpy cannot be imported")])
def test_unusable_backend_is_one_line_and_exit_2(value, says):
    import importlib.util
    import os
    import subprocess

    if value == "rclpy" and importlib.util.find_spec("rclpy") is not None:
        pytest.skip("rclpy is importable here, so HAND_RMW=rclpy is usable")
    done = subprocess.run([sys.executable, "-c", "import hand_runtime"], capture_output=True,
                          text=True, timeout=60, env={**os.environ, "HAND_RMW": value})
    assert done.returncode == 2 and says in done.stderr, done.stderr
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1

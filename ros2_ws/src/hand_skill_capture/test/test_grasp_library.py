"""Grasp library: the file format, `hand-capture save` and grasp_player_node over DDS."""

import subprocess
import sys
import time

import numpy as np
import pytest

import hand_runtime as rt
from hand_description import load_hand
from hand_runtime.testing import NodeProcess, spin_until
from hand_skill_capture.capture_pipeline import JOINT_NAMES
from hand_skill_capture.grasp_library import GraspRecording, grasp_path

PUPIN = load_hand("pupin")
MCP = PUPIN.joint_names.index("index_mcp")


def ramp(n=30):
    t = np.arange(n) / 30.0
    robot = np.zeros((n, 23))
    robot[:, MCP] = np.linspace(0.0, 1.2, n)
    human = np.zeros((n, 22))
    human[:, JOINT_NAMES.index("index_mcp")] = np.linspace(0.0, 1.2, n)
    return GraspRecording("ramp", t, list(JOINT_NAMES), human, PUPIN.joint_names, robot)


def test_round_trip_and_interpolation(tmp_path):
    rec = ramp()
    back = GraspRecording.load(rec.save(tmp_path / "ramp.yaml"))
    np.testing.assert_allclose(back.robot, rec.robot, atol=1e-5)
    assert back.robot_at(rec.duration / 2)[MCP] == pytest.approx(0.6, abs=1e-3)
    assert back.robot_at(99.0)[MCP] == pytest.approx(1.2)  # held after the end
    assert grasp_path("cyl", tmp_path) == tmp_path / "cyl.yaml"
    with pytest.raises(ValueError, match="grasp name"):
        grasp_path("bad name!", tmp_path)
    (tmp_path / "bad.yaml").write_text("name: x\n")
    with pytest.raises(ValueError, match="not a recorded grasp"):
        GraspRecording.load(tmp_path / "bad.yaml")


def test_save_records_what_the_capture_publishes(tmp_path, rt_node):
    js_pub = rt_node.create_publisher(rt.msg_type("sensor_msgs/msg/JointState"),
                                      "/hand/capture/human_joint_states", 10)
    jt_pub = rt_node.create_publisher(rt.msg_type("trajectory_msgs/msg/JointTrajectory"),
                                      "/hand/joint_targets", 10)
    proc = subprocess.Popen([sys.executable, "-m", "hand_skill_capture.cli", "save", "--name",
                             "ramp", "--duration", "2.5", "--library", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    rec = ramp(90)
    try:
        deadline = time.monotonic() + 40
        while jt_pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            spin_until(rt_node, lambda: False, 0.1)
        for i in range(len(rec.times)):
            sec, nsec = 100 + i // 30, (i % 30) * 33_333_333
            js = rt.msg_type("sensor_msgs/msg/JointState")()
            js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
            js.name, js.position = list(JOINT_NAMES), rec.human[i].tolist()
            # as capture_node publishes: the joint states with the image stamp, then the
            # targets with stamp 0 ("start on arrival"), and no targets at all for a
            # frame tracked too poorly (every 7th here)
            jt = rt.msg_type("trajectory_msgs/msg/JointTrajectory")()
            jt.joint_names = PUPIN.joint_names
            point = rt.msg_type("trajectory_msgs/msg/JointTrajectoryPoint")()
            point.positions = rec.robot[i].tolist()
            jt.points = [point]
            js_pub.publish(js)
            if i % 7 != 3:
                jt_pub.publish(jt)
            spin_until(rt_node, lambda: False, 1 / 30)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    saved = GraspRecording.load(tmp_path / "ramp.yaml")
    assert len(saved.times) >= 20 and saved.robot_joints == PUPIN.joint_names
    assert np.all(np.diff(saved.robot[:, MCP]) > 0)  # in order, nothing mixed up
    np.testing.assert_allclose(saved.human[:, JOINT_NAMES.index("index_mcp")],
                               saved.robot[:, MCP], atol=1e-4)


def test_save_without_a_capture_says_so(tmp_path):
    r = subprocess.run([sys.executable, "-m", "hand_skill_capture.cli", "save", "--name", "x",
                        "--wait", "1", "--library", str(tmp_path)], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "retarget:=true" in r.stderr and "Traceback" not in r.stderr


def test_player_plays_the_grasp_on_joint_targets(tmp_path, rt_node):
    rec = ramp(30)
    rec.robot[:, PUPIN.joint_names.index("index_pip")] = 9.0  # past the limit: clamped
    rec.save(tmp_path / "ramp.yaml")
    got = []
    rt_node.create_subscription(rt.msg_type("trajectory_msgs/msg/JointTrajectory"),
                                "/hand/joint_targets", got.append, 100)
    with NodeProcess([sys.executable, "-m", "hand_skill_capture.grasp_player_node", "--ros-args",
                      "-p", "grasp:=ramp", "-p", f"library:={tmp_path}"]) as player:
        assert spin_until(rt_node, lambda: len(got) >= 45, 40), player.output[-2000:]
    q = np.array([m.points[0].positions for m in got])
    assert list(got[0].joint_names) == PUPIN.joint_names
    # "start on arrival": a controller on the simulator's /clock must not wait for a
    # wall-clock stamp (it would wait decades)
    assert all(m.header.stamp.sec == 0 and m.header.stamp.nanosec == 0 for m in got)
    assert np.all(np.diff(q[:, MCP]) >= -1e-9) and q[-1, MCP] == pytest.approx(1.2)
    lo, hi = PUPIN.joint_limits.T
    assert np.all(q <= hi + 1e-9) and np.all(q >= lo - 1e-9)
    missing = subprocess.run([sys.executable, "-m", "hand_skill_capture.grasp_player_node",
                              "--ros-args", "-p", "grasp:=nothing", "-p", f"library:={tmp_path}"],
                             capture_output=True, text=True, timeout=60)
    assert missing.returncode == 2 and "no recorded grasp" in missing.stderr


@pytest.mark.parametrize("name", ["../evil", "a/b", "/tmp/x", "x.yaml", "", "a b", ".."])
def test_save_refuses_a_name_that_is_not_a_name(tmp_path, name):
    r = subprocess.run([sys.executable, "-m", "hand_skill_capture.cli", "save", "--name", name,
                        "--wait", "0.1", "--library", str(tmp_path / "lib")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "grasp name" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "lib").exists() and not (tmp_path / "evil.yaml").exists()

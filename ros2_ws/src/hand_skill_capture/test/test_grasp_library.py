"""Grasp library: the file format, `hand-capture save` and grasp_player_node over rclpy."""

import subprocess
import sys

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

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
    """`save` writes the frames that had targets, each row its own frame's pair, in order, at its stamp."""
    # deep writer histories: a reader stalled by the machine's load is resent what it missed
    js_pub = rt_node.create_publisher(JointState, "/hand/capture/human_joint_states", 1000)
    jt_pub = rt_node.create_publisher(JointTrajectory, "/hand/joint_targets", 1000)
    proc = subprocess.Popen([sys.executable, "-m", "hand_skill_capture.cli", "save", "--name",
                             "ramp", "--duration", "2.5", "--library", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    step = 1e-3  # rad per frame: frame i is recognised by its angle (files keep 5 decimals)
    try:
        assert spin_until(rt_node, lambda: jt_pub.get_subscription_count() > 0
                          and js_pub.get_subscription_count() > 0, 60)
        i = 0
        # frames until the save has finished, however many its 2.5 s take on this machine
        while proc.poll() is None and i < 20000:
            sec, nsec = 100 + i // 30, (i % 30) * 33_333_333
            js = JointState()
            js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
            js.name = list(JOINT_NAMES)
            js.position = [0.0] * len(JOINT_NAMES)
            js.position[JOINT_NAMES.index("index_mcp")] = i * step
            # as capture_node publishes: the joint states with the image stamp, then the
            # targets with stamp 0 ("start on arrival"), and no targets at all for a
            # frame tracked too poorly (every 7th here)
            jt = JointTrajectory()
            jt.joint_names = PUPIN.joint_names
            point = JointTrajectoryPoint()
            point.positions = [0.0] * len(PUPIN.joint_names)
            point.positions[MCP] = i * step
            jt.points = [point]
            js_pub.publish(js)
            if i % 7 != 3:
                jt_pub.publish(jt)
            spin_until(rt_node, lambda: False, 1 / 30)
            i += 1
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    saved = GraspRecording.load(tmp_path / "ramp.yaml")
    assert saved.robot_joints == PUPIN.joint_names and len(saved.times) >= 5
    frames = np.round(saved.robot[:, MCP] / step).astype(int)
    np.testing.assert_allclose(saved.robot[:, MCP], frames * step, atol=1e-5)
    # frames with targets only, in order; (nearly) all of them in the recorded span
    assert np.all(np.diff(frames) > 0) and not np.any(frames % 7 == 3), frames
    with_targets = [f for f in range(frames[0], frames[-1] + 1) if f % 7 != 3]
    assert len(frames) >= 0.9 * len(with_targets), frames
    np.testing.assert_allclose(saved.human[:, JOINT_NAMES.index("index_mcp")],
                               saved.robot[:, MCP], atol=1e-5)
    stamps = 100 + frames // 30 + (frames % 30) * 33_333_333e-9
    np.testing.assert_allclose(saved.times, stamps - stamps[0], atol=1e-4)  # 4 decimals


def test_save_without_a_capture_says_so(tmp_path):
    """With no capture running, `save` gives up after --wait with a hint, exit 2."""
    r = subprocess.run([sys.executable, "-m", "hand_skill_capture.cli", "save", "--name", "x",
                        "--wait", "1", "--library", str(tmp_path)], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "retarget:=true" in r.stderr and "Traceback" not in r.stderr


def test_player_plays_the_grasp_on_joint_targets(tmp_path, rt_node):
    """At 30 Hz the player plays the grasp to its end, clamped, stamp 0; unknown: exit 2.
    (hand_bringup's config/grasp_player.yaml is checked against the parameters there.)"""
    # 45 ticks of the timer are at least 44 periods of 1/30 s: past the recording's 1 s
    rec = ramp(30)
    rec.robot[:, PUPIN.joint_names.index("index_pip")] = 9.0  # past the limit: clamped
    rec.save(tmp_path / "ramp.yaml")
    got = []
    rt_node.create_subscription(JointTrajectory, "/hand/joint_targets", got.append, 100)
    with NodeProcess([sys.executable, "-m", "hand_skill_capture.grasp_player_node", "--ros-args",
                      "-p", "rate:=30.0", "-p", "loop:=false", "-p", "grasp:=ramp",
                      "-p", f"library:={tmp_path}"]) as player:
        assert spin_until(rt_node, lambda: len(got) >= 45, 90), player.output[-2000:]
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
    """A grasp name that is a path or empty is refused (exit 2) and nothing is written."""
    r = subprocess.run([sys.executable, "-m", "hand_skill_capture.cli", "save", "--name", name,
                        "--wait", "0.1", "--library", str(tmp_path / "lib")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "grasp name" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "lib").exists() and not (tmp_path / "evil.yaml").exists()

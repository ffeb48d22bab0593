"""Calibration with markers that the flat pose never shows (a user ran the capture on the
demonstrator's cylindrical grasp, which never holds a flat hand): no exception, a clear
warning, the calibration keeps waiting, nothing is published from an uncalibrated skeleton."""

import re
import sys

import numpy as np
import pytest
import synthetic_hand as sh
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from hand_runtime.testing import NodeProcess, spin_until
from hand_skill_capture import skeleton as sk
from hand_skill_capture.capture_pipeline import HandCapture

HIDDEN = [sk.MARKERS.index(m) for m in ("marker_thumb_tip", "marker_little_tip",
                                        "marker_little_mcp")]


def frame(q, rng, hide=()):
    pts = sh.markers(q) + rng.normal(0, 0.0005, (22, 3))
    conf = np.ones(22)
    conf[list(hide)] = 0.0
    pts[list(hide)] = np.nan
    return pts, conf


def test_core_waits_while_flat_pose_misses_markers_then_recovers():
    rng = np.random.default_rng(3)
    cap = HandCapture(n_flat=6, n_motion=8, motion_stride=1)
    t = 0.0
    for _ in range(30):  # far more than n_flat frames, always missing three markers
        out = cap.process(t, *frame(np.zeros(22), rng, HIDDEN))
        t += 1 / 30
        assert out is None
    assert not cap.calibrated and cap.skeleton is None
    problem = cap.calibration_problem
    assert problem and "flat, open hand" in problem and "19 of 22" in problem, problem
    assert all(sk.MARKERS[i] in problem for i in HIDDEN)
    assert cap.predicted_points(t) is None  # no skeleton to label with either
    # the subject opens the hand: calibration goes on from the frames now seen in full
    for _ in range(6):
        assert cap.process(t, *frame(np.zeros(22), rng)) is None
        t += 1 / 30
    assert cap.calibration_problem is None
    for _ in range(40):
        if cap.calibrated:
            break
        assert cap.process(t, *frame(sh.random_pose(rng, scale=0.5, wrist=0.1), rng)) is None
        t += 1 / 30
    assert cap.calibrated
    assert cap.process(t, *frame(np.zeros(22), rng)) is not None


def test_core_refuses_a_bent_or_moving_hand_with_all_markers_seen():
    """Every marker seen is not enough: the flat frames define all joint angles as zero, so
    a grasp (fingers curled) or a moving hand is refused with a clear reason, and the
    calibration goes on once the hand is flat and still."""
    from hand_skill_capture.capture_pipeline import JOINT_NAMES
    rng = np.random.default_rng(5)
    grasp = np.zeros(22)
    for f in ("index", "middle", "ring", "little"):
        for j, v in (("mcp", 0.8), ("pip", 0.9), ("dip", 0.6)):
            grasp[JOINT_NAMES.index(f"{f}_{j}")] = v
    cap = HandCapture(n_flat=5, n_motion=8, motion_stride=1)
    t = 0.0
    for _ in range(12):
        assert cap.process(t, *frame(grasp, rng)) is None
        t += 1 / 30
    problem = cap.calibration_problem
    assert problem and "flat, open hand" in problem and "index bent" in problem, problem
    assert "little bent" in problem
    moving = HandCapture(n_flat=5, n_motion=8, motion_stride=1)
    for i in range(5):
        q = np.zeros(22)
        q[JOINT_NAMES.index("wrist_pitch")] = 0.08 * i  # the hand tips over 20 deg
        assert moving.process(i / 30, *frame(q, rng)) is None
    assert "moved" in moving.calibration_problem, moving.calibration_problem
    # the hand opens flat and holds still: the flat phase completes
    for _ in range(5):
        assert cap.process(t, *frame(np.zeros(22), rng)) is None
        t += 1 / 30
    assert cap.calibration_problem is None and cap.calibration_progress >= 5 / 13


def test_core_restarts_when_the_fit_fails(monkeypatch):
    rng = np.random.default_rng(4)
    cap = HandCapture(n_flat=3, n_motion=4, motion_stride=1)

    def broken(*args, **kwargs):
        raise ValueError("singular flat pose")
    monkeypatch.setattr(sk, "calibrate", broken)
    for i in range(3):
        assert cap.process(i / 30, *frame(np.zeros(22), rng)) is None
    assert not cap.calibrated and cap.calibration_restarts == 1
    assert "restarted" in cap.calibration_problem and cap.calibration_progress == 0.0


@pytest.mark.timeout(300)  # two nodes on a loaded machine
def test_node_on_cylindrical_grasp_warns_and_publishes_nothing(rt_node):
    """A grasp with no flat hand: the node runs on, warns why at most every 5 s, publishes nothing."""
    published = []
    for topic, msg_type in [("/hand/capture/human_joint_states", JointState),
                            ("/hand/joint_targets", JointTrajectory),
                            ("/hand/capture/markers", MarkerArray)]:
        rt_node.create_subscription(msg_type, topic, published.append, 10)
    seen = []
    rt_node.create_subscription(JointState, "/hand/demonstrator/joint_states", seen.append, 10)
    demo = NodeProcess([sys.executable, "-m", "hand_sim.demonstrator_node", "--ros-args",
                        "-p", "grasp:=cylindrical", "-p", "rate:=15.0"])
    cap = NodeProcess([sys.executable, "-m", "hand_skill_capture.capture_node", "--ros-args",
                       "-p", "retarget:=true", "-p", "calibration_flat_frames:=5"])
    refusal = "calibration needs a flat, open hand"
    with demo, cap:
        # refused either way: markers hidden by the grasp, or all seen but the fingers bent
        # (which one depends on the demonstrator's rendering of the grasp)
        ok = spin_until(rt_node, lambda: refusal in cap.output, 120)
        assert ok, (cap.output[-3000:], demo.output[-2000:])
        n = len(seen)
        # the refusal again, with frames sent to the node in between (however slow)
        ok = spin_until(rt_node, lambda: cap.output.count(refusal) >= 2 and len(seen) >= n + 5,
                        120)
        assert ok, (cap.output[-3000:], demo.output[-2000:])
        assert cap.proc.poll() is None, cap.output[-3000:]
    assert "Traceback" not in cap.output and "failed" not in cap.output, cap.output[-3000:]
    assert "calibration needs a flat, open hand facing the camera" in cap.output
    # rate limited: repeats at least 5 s apart on the node's own log clock
    stamps = [float(t) for t in re.findall(
        r"\[WARN\] \[(\d+\.\d+)\] \[[^\]]*\]: " + re.escape(refusal), cap.output)]
    assert len(stamps) >= 2 and np.all(np.diff(stamps) >= 5.0 - 1e-3), stamps
    assert cap.proc.returncode == 0, cap.output[-3000:]
    assert published == []

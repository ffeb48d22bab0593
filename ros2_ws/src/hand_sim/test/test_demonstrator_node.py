"""demonstrator_node in its own process (started the way a user does, with `hand run`),
watched over real rclpy (Fast DDS) on loopback by a probe node. Its frame rate is a
benchmark (bench/camera_render.py --node), not a test."""

import subprocess
import sys

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image, JointState
from visualization_msgs.msg import MarkerArray

from hand_description import load_hand
from hand_runtime.testing import NodeProcess, spin_until
from hand_sim.kinect import KinectIntrinsics

HAND = load_hand("human22")
TOPICS = {
    "/camera/rgb/image_raw": Image,
    "/camera/depth_registered/image_raw": Image,
    "/camera/rgb/camera_info": CameraInfo,
    "/hand/demonstrator/joint_states": JointState,
    "/hand/demonstrator/markers": MarkerArray,
}
TIMEOUT = 60.0


@pytest.fixture(scope="module")
def demonstrator():
    argv = [sys.executable, "-m", "hand_bringup", "run", "hand_sim", "demonstrator_node",
            "--ros-args", "-p", "grasp:=cylindrical"]
    with NodeProcess(argv) as proc:
        yield proc
    assert proc.proc.returncode == 0, proc.output[-3000:]
    assert "Traceback" not in proc.output, proc.output[-3000:]


def test_frames_and_ground_truth_share_stamps_and_are_consistent(demonstrator, rt_node):
    """A frame's images, camera info, joints and markers share its stamp and agree with each other."""
    # images 640x480 rgb8 / 16UC1 mm, markers on the hand in the depth image, joints in limits
    got = {topic: [] for topic in TOPICS}
    for topic, msg_type in TOPICS.items():
        qos = qos_profile_sensor_data if "image_raw" in topic else 10
        rt_node.create_subscription(msg_type, topic,
                                    lambda msg, topic=topic: got[topic].append(msg), qos)

    def stamps(topic):
        if topic.endswith("markers"):
            return {(m.markers[0].header.stamp.sec, m.markers[0].header.stamp.nanosec)
                    for m in got[topic]}
        return {(m.header.stamp.sec, m.header.stamp.nanosec) for m in got[topic]}

    def shared():
        """Stamps heard on every topic (best-effort images may be dropped, not counted)."""
        return set.intersection(*(stamps(topic) for topic in TOPICS))

    # every topic of a frame carries the frame's stamp: frames heard whole on all five
    assert spin_until(rt_node, lambda: len(shared()) >= 3, TIMEOUT), (
        {k: len(v) for k, v in got.items()}, demonstrator.output[-2000:])
    # and none carries a stamp of its own (ground truth and images of the same frames),
    # between the first and last frames every topic was heard on (topics match at
    # different times: one may hear a frame before another was subscribed)
    frames = stamps("/hand/demonstrator/joint_states")
    first, last = min(shared()), max(frames)
    for topic in TOPICS:
        assert {s for s in stamps(topic) if first <= s <= last} <= frames, topic

    intr = KinectIntrinsics()
    rgb, depth = got["/camera/rgb/image_raw"][-1], got["/camera/depth_registered/image_raw"][-1]
    assert (rgb.width, rgb.height, rgb.encoding, rgb.step) == (640, 480, "rgb8", 1920)
    assert (depth.width, depth.height, depth.encoding, depth.step) == (640, 480, "16UC1", 1280)
    assert rgb.header.frame_id == depth.header.frame_id == "camera_rgb_optical_frame"
    depth_mm = np.frombuffer(depth.data.tobytes(), dtype="<u2").reshape(480, 640)
    assert 0.5 < np.mean(depth_mm > 0) < 1.0  # mostly valid, some shadow and dropout
    info = got["/camera/rgb/camera_info"][-1]
    np.testing.assert_allclose(np.array(info.k).reshape(3, 3), intr.K)

    joints = got["/hand/demonstrator/joint_states"][-1]
    assert list(joints.name) == HAND.joint_names
    q = np.array(joints.position)
    assert np.all(q >= HAND.joint_limits[:, 0] - 1e-9) and np.all(q <= HAND.joint_limits[:, 1] + 1e-9)
    markers = got["/hand/demonstrator/markers"][-1].markers
    assert [m.text for m in markers] == HAND.marker_names
    assert all(m.header.frame_id == "camera_rgb_optical_frame" for m in markers)
    points = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z]
                       for m in markers])
    assert np.all((points[:, 2] > 0.55) & (points[:, 2] < 0.95))  # 70-80 cm, give or take
    # the markers lie on the hand in the depth image: most project onto pixels whose
    # measured depth is within a few cm of the marker (self-occlusion hides some)
    uv = np.rint(intr.project(points)).astype(int)
    near = [abs(depth_mm[v, u] / 1000 - z) < 0.03 for (u, v), z in zip(uv, points[:, 2])
            if depth_mm[v, u]]
    assert sum(near) >= 10


def test_bad_parameters_exit_with_one_line():
    """An unknown grasp, a distance or rate out of range: exit 2, one line, no traceback."""
    for param, message in [("grasp:=juggle", "grasp must be one of"),
                           ("distance:=0.1", "distance"), ("rate:=500.0", "rate")]:
        result = subprocess.run([sys.executable, "-m", "hand_sim.demonstrator_node",
                                 "--ros-args", "-p", param], capture_output=True, text=True,
                                timeout=60)
        assert result.returncode == 2, result.stderr
        assert message in result.stderr and "Traceback" not in result.stderr


def test_help_lists_parameters():
    """--help lists every parameter and exits 0."""
    result = subprocess.run([sys.executable, "-m", "hand_sim.demonstrator_node", "--help"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    for name in ("grasp", "loop", "speed", "distance", "drift", "rate", "depth_noise"):
        assert name in result.stdout


def test_no_rendering_without_camera_subscribers(rt_node):
    """Without image subscribers the node renders nothing (its /diagnostics counts), with one it renders."""
    # frames published and rendered are counts, so a slow machine changes nothing
    got, images, diags = [], [], []

    def camera_status():
        """The demonstrator's latest status on /diagnostics and its values, or None."""
        for array in reversed(diags):
            for status in array.status:
                if status.name == "/hand/idle_demonstrator: camera":
                    return status, {kv.key: int(kv.value) for kv in status.values}
        return None

    def idle_for(frames):
        found = camera_status()
        return found is not None and found[1]["frames"] >= frames

    # a node and images of its own: the module's demonstrator may still be running
    argv = [sys.executable, "-m", "hand_sim.demonstrator_node", "--ros-args",
            "-r", "__node:=idle_demonstrator", "-r", "/camera/rgb/image_raw:=/idle/rgb",
            "-r", "/camera/depth_registered/image_raw:=/idle/depth"]
    with NodeProcess(argv) as proc:
        rt_node.create_subscription(JointState, "/hand/demonstrator/joint_states",
                                    got.append, 10)
        rt_node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
        assert spin_until(rt_node, lambda: len(got) >= 30 and idle_for(30), TIMEOUT), \
            proc.output
        status, values = camera_status()
        assert values["frames_rendered"] == 0 and status.message.startswith("idle"), status
        rt_node.create_subscription(Image, "/idle/rgb", images.append,
                                    qos_profile_sensor_data, raw=True)
        assert spin_until(rt_node, lambda: len(images) >= 3, TIMEOUT), proc.output
        before = len(diags)
        assert spin_until(rt_node, lambda: len(diags) > before and camera_status()[1][
            "frames_rendered"] >= len(images), TIMEOUT), proc.output
        assert camera_status()[0].message.startswith("rendering")

"""demonstrator_node in its own process (started the way a user does, with `hand run`),
watched over real DDS on loopback: rates by `hand topic hz`, content by a probe node."""

import os
import subprocess
import sys

import numpy as np
import pytest

import hand_runtime as rt
from hand_description import load_hand
from hand_runtime.testing import NodeProcess, spin_until
from hand_sim.kinect import KinectIntrinsics

HAND = load_hand("human22")
TOPICS = {
    "/camera/rgb/image_raw": "sensor_msgs/msg/Image",
    "/camera/depth_registered/image_raw": "sensor_msgs/msg/Image",
    "/camera/rgb/camera_info": "sensor_msgs/msg/CameraInfo",
    "/hand/demonstrator/joint_states": "sensor_msgs/msg/JointState",
    "/hand/demonstrator/markers": "visualization_msgs/msg/MarkerArray",
}


@pytest.fixture(scope="module")
def demonstrator():
    argv = [sys.executable, "-m", "hand_bringup", "run", "hand_sim", "demonstrator_node",
            "--ros-args", "-p", "grasp:=cylindrical"]
    with NodeProcess(argv) as proc:
        yield proc
    assert proc.proc.returncode == 0, proc.output[-3000:]
    assert "Traceback" not in proc.output, proc.output[-3000:]


def hz(topic, seconds):
    result = subprocess.run([sys.executable, "-m", "hand_bringup", "topic", "hz", topic,
                             "--duration", str(seconds)], capture_output=True, text=True,
                            timeout=seconds + 60)
    assert result.returncode == 0, result.stderr
    rates = [float(line.split()[-1]) for line in result.stdout.splitlines()
             if line.startswith("average rate:")]
    assert rates, result.stdout + result.stderr
    return rates[-1], result.stdout


def test_images_at_30_hz(demonstrator):
    rate, report = hz("/camera/rgb/image_raw", 8)
    assert 27.0 <= rate <= 33.0, report + demonstrator.output[-2000:]


def test_frames_and_ground_truth_share_stamps_and_are_consistent(demonstrator, rt_node):
    got = {topic: [] for topic in TOPICS}
    for topic, type_name in TOPICS.items():
        qos = rt.qos_profile_sensor_data if "image_raw" in topic else 10
        rt_node.create_subscription(rt.msg_type(type_name), topic,
                                    lambda msg, topic=topic: got[topic].append(msg), qos)
    assert spin_until(rt_node, lambda: all(len(v) >= 15 for v in got.values()), 40), (
        {k: len(v) for k, v in got.items()}, demonstrator.output[-2000:])

    def stamps(topic):
        if topic.endswith("markers"):
            return {(m.markers[0].header.stamp.sec, m.markers[0].header.stamp.nanosec)
                    for m in got[topic]}
        return {(m.header.stamp.sec, m.header.stamp.nanosec) for m in got[topic]}

    rgb_stamps = stamps("/camera/rgb/image_raw")
    for topic in TOPICS:
        assert len(rgb_stamps & stamps(topic)) >= 0.6 * len(rgb_stamps), topic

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
    for param, message in [("grasp:=juggle", "grasp must be one of"),
                           ("distance:=0.1", "distance"), ("rate:=500.0", "rate")]:
        result = subprocess.run([sys.executable, "-m", "hand_sim.demonstrator_node",
                                 "--ros-args", "-p", param], capture_output=True, text=True,
                                timeout=60)
        assert result.returncode == 2, result.stderr
        assert message in result.stderr and "Traceback" not in result.stderr


def test_help_lists_parameters():
    result = subprocess.run([sys.executable, "-m", "hand_sim.demonstrator_node", "--help"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    for name in ("grasp", "loop", "speed", "distance", "drift", "rate", "depth_noise"):
        assert name in result.stdout


def _cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_no_rendering_without_camera_subscribers(rt_node):
    """Ground truth keeps coming; the renderer (most of the CPU) rests until someone
    subscribes to the images. Both phases measured in the same run: CPU per frame."""
    got, images = [], []

    def cpu_per_frame(proc, seconds=3.0):
        cpu0, n0 = _cpu_seconds(proc.proc.pid), len(got)
        spin_until(rt_node, lambda: False, seconds)
        return (_cpu_seconds(proc.proc.pid) - cpu0) / max(1, len(got) - n0), len(got) - n0

    with NodeProcess([sys.executable, "-m", "hand_sim.demonstrator_node"]) as proc:
        rt_node.create_subscription(rt.msg_type("sensor_msgs/msg/JointState"),
                                    "/hand/demonstrator/joint_states", got.append, 10)
        # past start-up (imports, discovery), which costs more than a few frames
        assert spin_until(rt_node, lambda: len(got) >= 40, 60), proc.output
        idle, idle_frames = cpu_per_frame(proc)
        rt_node.create_subscription(rt.msg_type("sensor_msgs/msg/Image"),
                                    "/camera/rgb/image_raw", images.append,
                                    rt.qos_profile_sensor_data, raw=True)
        assert spin_until(rt_node, lambda: len(images) >= 3, 20), proc.output
        watched, _ = cpu_per_frame(proc)
    assert idle_frames >= 20  # ground truth still published without camera subscribers
    assert idle < 0.5 * watched, (idle, watched)

"""capture_node in its own process, fed by the real demonstrator_node (or by bad input from
a probe) over Cyclone DDS on loopback."""

import sys

import numpy as np
import pytest

import hand_runtime as rt
from hand_description import load_hand
from hand_runtime.testing import NodeProcess, spin_until
from hand_skill_capture.capture_pipeline import JOINT_NAMES

PUPIN = load_hand("pupin")


@pytest.fixture(scope="module")
def subject_file(tmp_path_factory):
    """The demonstrator's subject, calibrated from its true marker points (flat, then the
    calibration motion) in its camera frame."""
    import demonstrator_capture as dc
    from hand_skill_capture import skeleton as sk
    truth = []
    with dc.Demonstrator("open_close") as d:
        for q in dc.calibration_sequence():
            truth.append(dc.render_pose(d, q)[2])
    truth = np.array(truth)
    path = tmp_path_factory.mktemp("subject") / "subject.yaml"
    sk.calibrate(truth[:6], truth[6:]).to_yaml(path)
    return path


def capture(*params):
    args = [a for p in params for a in ("-p", p)]
    return NodeProcess([sys.executable, "-m", "hand_skill_capture.capture_node", "--ros-args",
                        *args])


def test_demonstrator_to_capture_to_joint_targets(subject_file, rt_node):
    got = {"human": [], "targets": [], "truth": [], "markers": [], "debug": []}
    subs = [("human", "/hand/capture/human_joint_states", "sensor_msgs/msg/JointState"),
            ("targets", "/hand/joint_targets", "trajectory_msgs/msg/JointTrajectory"),
            ("truth", "/hand/demonstrator/joint_states", "sensor_msgs/msg/JointState"),
            ("markers", "/hand/capture/markers", "visualization_msgs/msg/MarkerArray"),
            ("debug", "/hand/capture/debug_image", "sensor_msgs/msg/Image")]
    for key, topic, type_name in subs:
        rt_node.create_subscription(rt.msg_type(type_name), topic,
                                    lambda m, key=key: got[key].append(m), 50)
    demo = NodeProcess([sys.executable, "-m", "hand_sim.demonstrator_node", "--ros-args",
                        "-p", "grasp:=open_close", "-p", "rate:=15.0"])
    with demo, capture(f"subject_file:={subject_file}", "retarget:=true") as cap:
        ok = spin_until(rt_node, lambda: len(got["targets"]) >= 20 and len(got["truth"]) >= 20, 90)
        assert ok, ({k: len(v) for k, v in got.items()}, cap.output[-3000:], demo.output[-2000:])
    assert "Traceback" not in cap.output, cap.output[-3000:]
    human = got["human"][-1]
    assert list(human.name) == list(JOINT_NAMES)
    lo, hi = PUPIN.joint_limits.T
    for t in got["targets"]:
        assert list(t.joint_names) == PUPIN.joint_names and len(t.points) == 1
        # start on arrival: the camera's wall-clock stamp would hold a sim-time controller
        assert (t.header.stamp.sec, t.header.stamp.nanosec) == (0, 0)
        q = np.array(t.points[0].positions)
        assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
    assert len(got["markers"][-1].markers) == 22
    assert got["debug"][-1].encoding == "rgb8"
    # the captured joints follow the demonstrator's at the same stamps (open hand: all seen)
    truth = {(m.header.stamp.sec, m.header.stamp.nanosec): np.array(m.position) for m in got["truth"]}
    errs = [np.array(m.position) - truth[(m.header.stamp.sec, m.header.stamp.nanosec)]
            for m in got["human"][5:] if (m.header.stamp.sec, m.header.stamp.nanosec) in truth]
    assert len(errs) >= 10
    assert np.rad2deg(np.median(np.abs(errs))) < 5.0


def test_save_records_the_real_capture(subject_file, rt_node, tmp_path):
    """`hand-capture save` against the real capture_node (fed by the demonstrator), whose
    joint_targets carry stamp 0: each saved row is the pair that node published for one
    frame (the targets are the retargeted human joints of that frame)."""
    import subprocess
    from hand_skill_capture.grasp_library import GraspRecording
    from hand_skill_capture.retarget import Retargeter
    human: dict = {}
    rt_node.create_subscription(
        rt.msg_type("sensor_msgs/msg/JointState"), "/hand/capture/human_joint_states",
        lambda m: human.__setitem__(round(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, 6),
                                    np.array(m.position)), 50)
    demo = NodeProcess([sys.executable, "-m", "hand_sim.demonstrator_node", "--ros-args",
                        "-p", "grasp:=open_close", "-p", "rate:=15.0"])
    with demo, capture(f"subject_file:={subject_file}", "retarget:=true") as cap:
        # spun while the save runs: a reader left unspun keeps only its last 50 messages
        save = subprocess.Popen([sys.executable, "-m", "hand_skill_capture.cli", "save",
                                 "--name", "real", "--duration", "3", "--wait", "60", "--out",
                                 str(tmp_path / "sub" / "real.yaml")],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        spin_until(rt_node, lambda: save.poll() is not None, 90)
        spin_until(rt_node, lambda: False, 0.2)
        save.kill()
        _, save_err = save.communicate(timeout=10)
    assert save.returncode == 0, (save_err, cap.output[-2000:])
    rec = GraspRecording.load(tmp_path / "sub" / "real.yaml")
    assert len(rec.times) >= 10 and rec.robot_joints == PUPIN.joint_names
    assert list(rec.human_joints) == list(JOINT_NAMES)
    retarget = Retargeter.from_yaml(None)
    for h, r in zip(rec.human, rec.robot):
        # the row's robot targets are what the node computed from the row's human joints
        np.testing.assert_allclose(retarget(h).positions, r, atol=2e-4)
    # the human rows are the node's joint states, with their image stamps' spacing
    # (the first row's stamp is found by the whole recording: a still hand gives several
    # frames the first row's angles, to the file's five decimals)
    stamps = np.array(sorted(human))

    def misfit(t0):
        near = [stamps[np.argmin(np.abs(stamps - (t0 + t)))] for t in rec.times]
        return max(max(abs(n - (t0 + t)) * 1e3, np.abs(human[n] - h).max() * 1e4)
                   for n, t, h in zip(near, rec.times, rec.human))
    candidates = [s for s in stamps if np.abs(human[s] - rec.human[0]).max() < 1e-4]
    assert candidates, "the first row is none of the node's joint states"
    assert min(misfit(t0) for t0 in candidates) < 1.0  # within 1 ms and 1e-4 rad


@pytest.mark.parametrize("params, says", [
    (("calibration_flat_frames:=0", "calibration_motion_frames:=0", "retarget:=true"),
     "calibration_flat_frames must be >= 1"),
    (("min_confidence:=1.5",), "min_confidence must be in [0, 1]"),
    (("sync_slop:=0.0",), "sync_slop must be > 0"),
    (("marker_radius:=-0.005",), "marker_radius must be > 0"),
])
def test_bad_parameters_are_refused_at_start(params, says):
    import subprocess
    args = [a for p in params for a in ("-p", p)]
    r = subprocess.run([sys.executable, "-m", "hand_skill_capture.capture_node", "--ros-args",
                        *args], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_a_calibration_file_out_of_physical_range_is_refused(tmp_path):
    import subprocess
    from hand_skill_capture.camera_calibration import CameraCalibration, DepthModel
    k = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
    good = CameraCalibration(640, 480, k, np.zeros(5), 0.2, DepthModel(0.98, 0.02))
    good.to_yaml(tmp_path / "good.yaml")
    assert CameraCalibration.from_yaml_checked(tmp_path / "good.yaml").width == 640
    k_bad = k.copy()
    k_bad[1, 1] = 2 * k[0, 0]  # fy twice fx: no such camera
    CameraCalibration(640, 480, k_bad, np.zeros(5), 0.2).to_yaml(tmp_path / "bad.yaml")
    r = subprocess.run([sys.executable, "-m", "hand_skill_capture.capture_node", "--ros-args",
                        "-p", f"calibration_file:={tmp_path / 'bad.yaml'}"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "out of physical range" in r.stderr and "fx/fy" in r.stderr
    assert "Traceback" not in r.stderr, r.stderr


def image(encoding, width, height, data, stamp=(1, 0)):
    msg = rt.msg_type("sensor_msgs/msg/Image")()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = "camera_rgb_optical_frame"
    msg.encoding, msg.width, msg.height = encoding, width, height
    msg.step = width * {"rgb8": 3, "mono8": 1, "16UC1": 2}[encoding]
    msg.data = np.asarray(data, np.uint8).reshape(-1)
    return msg


def test_bad_input_warns_and_publishes_nothing(subject_file, rt_node):
    published = []
    for topic, type_name in [("/hand/capture/human_joint_states", "sensor_msgs/msg/JointState"),
                             ("/hand/joint_targets", "trajectory_msgs/msg/JointTrajectory")]:
        rt_node.create_subscription(rt.msg_type(type_name), topic, published.append, 10)
    rgb_pub = rt_node.create_publisher(rt.msg_type("sensor_msgs/msg/Image"),
                                       "/camera/rgb/image_raw", 10)
    depth_pub = rt_node.create_publisher(rt.msg_type("sensor_msgs/msg/Image"),
                                         "/camera/depth_registered/image_raw", 10)
    info_pub = rt_node.create_publisher(rt.msg_type("sensor_msgs/msg/CameraInfo"),
                                        "/camera/rgb/camera_info", 10)
    w, h = 64, 48
    good_rgb = np.zeros((h, w, 3), np.uint8)
    zero_depth = np.zeros((h, w, 2), np.uint8)
    some_depth = np.full((h, w), 750, "<u2").view(np.uint8)
    with capture(f"subject_file:={subject_file}", "retarget:=true") as cap:
        spin_until(rt_node, lambda: rgb_pub.get_subscription_count() > 0
                   and depth_pub.get_subscription_count() > 0, 30)

        def send(rgb, depth, sec):
            rgb.header.stamp.sec = depth.header.stamp.sec = sec
            rgb_pub.publish(rgb)
            depth_pub.publish(depth)
            spin_until(rt_node, lambda: False, 0.3)

        # no camera_info yet
        send(image("rgb8", w, h, good_rgb), image("16UC1", w, h, some_depth), 1)
        assert spin_until(rt_node, lambda: "no camera_info" in cap.output, 15), cap.output[-2000:]
        info = rt.msg_type("sensor_msgs/msg/CameraInfo")()
        info.width, info.height = w, h
        info.k = [50.0, 0, 32, 0, 50.0, 24, 0, 0, 1]
        info.distortion_model = "plumb_bob"
        info.d = [0.0] * 5
        for _ in range(3):
            info_pub.publish(info)
        spin_until(rt_node, lambda: False, 0.5)
        send(image("mono8", w, h, np.zeros((h, w))), image("16UC1", w, h, some_depth), 2)
        assert spin_until(rt_node, lambda: "encoding 'mono8'" in cap.output, 15), cap.output[-2000:]
        send(image("rgb8", w, h, good_rgb), image("16UC1", w, h, zero_depth), 3)
        assert spin_until(rt_node, lambda: "all zero" in cap.output, 15), cap.output[-2000:]
        send(image("rgb8", w, h, good_rgb), image("16UC1", w // 2, h, some_depth[:, : w]), 4)
        assert spin_until(rt_node, lambda: "differ" in cap.output, 15), cap.output[-2000:]
        truncated = image("rgb8", w, h, good_rgb)
        truncated.data = truncated.data[:100]
        send(truncated, image("16UC1", w, h, some_depth), 5)
        assert spin_until(rt_node, lambda: "bytes, expected" in cap.output, 15), cap.output[-2000:]
        # a valid but empty scene: no hand, no output either
        send(image("rgb8", w, h, good_rgb), image("16UC1", w, h, some_depth), 6)
        spin_until(rt_node, lambda: False, 1.0)
    assert "Traceback" not in cap.output, cap.output[-3000:]
    assert cap.proc.returncode == 0
    assert published == []


def test_params_file_and_help():
    import subprocess
    from hand_skill_capture.retarget import default_config_path
    config = default_config_path().parent / "capture.yaml"
    r = subprocess.run([sys.executable, "-m", "hand_skill_capture.capture_node", "--help"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "retarget" in r.stdout and "subject_file" in r.stdout
    import yaml
    doc = yaml.safe_load(config.read_text())["/**/hand_capture"]["ros__parameters"]
    from hand_skill_capture.capture_node import CaptureNode
    assert set(doc) == {p.name for p in CaptureNode.PARAMETERS}
    bad = subprocess.run([sys.executable, "-m", "hand_skill_capture.capture_node", "--ros-args",
                          "-p", "subject_file:=/nonexistent/subject.yaml"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr, bad.stderr

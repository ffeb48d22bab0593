"""capture_node in its own process, fed by the real demonstrator_node (or by bad input from
a probe) over rclpy (Fast DDS) on loopback."""

import array
import sys
import time

import numpy as np
import pytest
from sensor_msgs.msg import CameraInfo, Image, JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from hand_description import load_hand
from hand_runtime.testing import NodeProcess, spin_until
from hand_skill_capture.capture_pipeline import JOINT_NAMES
from hand_skill_capture.image_input import decode_rgb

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
    # every other motion frame: the same segment lengths (to 1 um) in a tenth of the time
    sk.calibrate(truth[:6], truth[6::2]).to_yaml(path)
    return path


def capture(*params):
    args = [a for p in params for a in ("-p", p)]
    return NodeProcess([sys.executable, "-m", "hand_skill_capture.capture_node", "--ros-args",
                        *args])


@pytest.mark.timeout(300)  # two nodes and the subject fixture on a loaded machine
def test_demonstrator_to_capture_to_joint_targets(subject_file, rt_node):
    """Demonstrator images in: joint states at its image stamps, limited targets, 22 markers."""
    got = {"human": [], "targets": [], "truth": [], "markers": [], "debug": []}
    subs = [("human", "/hand/capture/human_joint_states", JointState),
            ("targets", "/hand/joint_targets", JointTrajectory),
            ("truth", "/hand/demonstrator/joint_states", JointState),
            ("markers", "/hand/capture/markers", MarkerArray),
            ("debug", "/hand/capture/debug_image", Image)]
    for key, topic, msg_type in subs:
        rt_node.create_subscription(msg_type, topic, lambda m, key=key: got[key].append(m), 50)
    demo = NodeProcess([sys.executable, "-m", "hand_sim.demonstrator_node", "--ros-args",
                        "-p", "grasp:=open_close", "-p", "rate:=15.0"])
    with demo, capture(f"subject_file:={subject_file}", "retarget:=true") as cap:
        ok = spin_until(rt_node, lambda: len(got["targets"]) >= 5 and got["markers"]
                        and got["debug"] and len(answered(got)) >= 3, 120)
        assert ok, ({k: len(v) for k, v in got.items()}, cap.output[-3000:], demo.output[-2000:])
        # the demonstrator's own joint states of the last frames answered may come later
        spin_until(rt_node, lambda: answered(got) <= {stamp(m) for m in got["truth"]}, 10)
    assert "Traceback" not in cap.output, cap.output[-3000:]
    assert all(list(m.name) == list(JOINT_NAMES) for m in got["human"])
    # the image stamp is carried through: every joint state is one of the camera's frames
    assert len(answered(got)) >= 3 and answered(got) <= {stamp(m) for m in got["truth"]}
    lo, hi = PUPIN.joint_limits.T
    for t in got["targets"]:
        assert list(t.joint_names) == PUPIN.joint_names and len(t.points) == 1
        # start on arrival: the camera's wall-clock stamp would hold a sim-time controller
        assert (t.header.stamp.sec, t.header.stamp.nanosec) == (0, 0)
        q = np.array(t.points[0].positions)
        assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
    assert len(got["markers"][-1].markers) == 22
    debug = got["debug"][-1]
    assert debug.encoding == "rgb8" and decode_rgb(debug).shape == (debug.height, debug.width, 3)


def stamp(msg) -> tuple[int, int]:
    return msg.header.stamp.sec, msg.header.stamp.nanosec


def answered(got: dict) -> set:
    """Stamps of the capture's joint states since the probe first heard the demonstrator
    (the two publishers may be discovered seconds apart)."""
    if not got["truth"]:
        return set()
    first = min(stamp(m) for m in got["truth"])
    return {stamp(m) for m in got["human"] if stamp(m) >= first}


def camera_messages(frame, intrinsics, sec: int, nanosec: int) -> tuple[Image, Image, CameraInfo]:
    """The demonstrator's frame as a Kinect driver publishes it (rgb8, 16UC1 mm, info)."""
    msgs = []
    for pixels, encoding in ((frame.rgb, "rgb8"), (frame.depth_mm, "16UC1")):
        m = image(encoding, pixels.shape[1], pixels.shape[0], pixels.view(np.uint8),
                  (sec, nanosec))
        msgs.append(m)
    info = CameraInfo()
    info.header = msgs[0].header
    info.width, info.height = intrinsics.width, intrinsics.height
    info.k = intrinsics.K.reshape(-1).tolist()
    info.distortion_model, info.d = "plumb_bob", [0.0] * 5
    return msgs[0], msgs[1], info


@pytest.mark.timeout(300)  # rendering, a node and the subject fixture on a loaded machine
def test_joint_angles_match_the_ground_truth_frame_by_frame(subject_file, rt_node):
    """The node's joint angles are the ground truth's within 5 deg (median), frame by frame."""
    # Frames fed one at a time at 15 Hz stamps, each sent (again, if lost) until its joint
    # states are out: every frame is processed, however fast the machine is.
    from hand_sim.demonstrator import Demonstrator
    rate = 15.0
    with Demonstrator("open_close", loop=False) as demo:
        frames = [demo.frame(i / rate) for i in range(int(demo.trajectory.period * rate))]
        intrinsics = demo.intrinsics
    answers: dict = {}
    rt_node.create_subscription(JointState, "/hand/capture/human_joint_states",
                                lambda m: answers.setdefault(stamp(m), np.array(m.position)),
                                50)
    rgb_pub = rt_node.create_publisher(Image, "/camera/rgb/image_raw", 2)
    depth_pub = rt_node.create_publisher(Image, "/camera/depth_registered/image_raw", 2)
    info_pub = rt_node.create_publisher(CameraInfo, "/camera/rgb/camera_info", 2)
    with capture(f"subject_file:={subject_file}", "debug_image:=false") as cap:
        assert spin_until(rt_node, lambda: rgb_pub.get_subscription_count() > 0
                          and depth_pub.get_subscription_count() > 0, 60), cap.output[-2000:]
        for i, frame in enumerate(frames):
            key = (1000 + int(i // rate), int(round((i % rate) / rate * 1e9)))
            msgs = camera_messages(frame, intrinsics, *key)
            deadline = time.monotonic() + 60
            while key not in answers and time.monotonic() < deadline:
                for pub, msg in zip((rgb_pub, depth_pub, info_pub), msgs):
                    pub.publish(msg)
                spin_until(rt_node, lambda: key in answers, 0.5)
            assert key in answers, (i, cap.output[-2000:])
    assert "Traceback" not in cap.output, cap.output[-3000:]
    keys = sorted(answers)
    errs = [answers[k] - f.joint_positions for k, f in zip(keys, frames)]
    assert np.rad2deg(np.median(np.abs(errs[5:]))) < 5.0


@pytest.mark.timeout(300)  # two nodes and the subject fixture on a loaded machine
def test_save_records_the_real_capture(subject_file, rt_node, tmp_path):
    """Each row `hand-capture save` writes from the real capture_node is one frame's pair."""
    # The node's joint_targets carry stamp 0; a row's targets must be the retargeted human
    # joints of that frame, and its time that frame's image stamp.
    import subprocess
    from hand_skill_capture.grasp_library import GraspRecording
    from hand_skill_capture.retarget import Retargeter
    human: dict = {}
    rt_node.create_subscription(
        JointState, "/hand/capture/human_joint_states",
        lambda m: human.__setitem__(round(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, 6),
                                    np.array(m.position)), 50)
    # a fast open-close (1.8 s) so that the 3 s recorded always hold motion: a still hand
    # would hide a row placed one frame off
    demo = NodeProcess([sys.executable, "-m", "hand_sim.demonstrator_node", "--ros-args",
                        "-p", "grasp:=open_close", "-p", "rate:=15.0", "-p", "speed:=2.0"])
    with demo, capture(f"subject_file:={subject_file}", "retarget:=true") as cap:
        # the probe hears the node before the save starts, so it has every frame the save
        # can record (a participant discovered late misses the first seconds)
        assert spin_until(rt_node, lambda: bool(human), 120), cap.output[-2000:]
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
    # rows are frames the node happened to process in 3 s (machine speed): a few suffice,
    # what is checked is that each row is one frame's pair
    assert len(rec.times) >= 3 and rec.robot_joints == PUPIN.joint_names
    assert list(rec.human_joints) == list(JOINT_NAMES)
    retarget = Retargeter.from_yaml(None)
    for h, r in zip(rec.human, rec.robot):
        # the row's robot targets are what the node computed from the row's human joints
        np.testing.assert_allclose(retarget(h).positions, r, atol=2e-4)
    # the human rows are the node's joint states at their image stamps: one offset t0 puts
    # the rows on joint states of the same angles, within 1 ms and 1e-4 rad, every row the
    # probe received (a loaded probe may miss a few; a row one frame off fails it)
    stamps = np.array(sorted(human))

    def rows_placed(t0: float) -> list[bool]:
        """Per row the probe has a joint state for (stamp t0 + t): are its angles the row's?"""
        placed = []
        for t, h in zip(rec.times, rec.human):
            near = stamps[np.argmin(np.abs(stamps - (t0 + t)))]
            if abs(near - (t0 + t)) < 1e-3:
                placed.append(bool(np.abs(human[near] - h).max() < 1e-4))
        return placed
    offsets = {round(s - t, 4) for t, h in zip(rec.times, rec.human) for s in stamps
               if np.abs(human[s] - h).max() < 1e-4}
    assert offsets, "no row is one of the node's joint states"
    best = max((rows_placed(t0) for t0 in offsets), key=lambda p: (all(p), len(p)))
    assert all(best) and len(best) >= 0.8 * len(rec.times), (best, len(rec.times),
                                                             len(stamps))


@pytest.mark.parametrize("params, says", [
    (("calibration_flat_frames:=0", "calibration_motion_frames:=0", "retarget:=true"),
     "calibration_flat_frames must be >= 1"),
    (("min_confidence:=1.5",), "min_confidence must be in [0, 1]"),
    (("sync_slop:=0.0",), "sync_slop must be > 0"),
    (("marker_radius:=-0.005",), "marker_radius must be > 0"),
    # rclpy's parameters are typed by their defaults: a frame count is an integer
    (("calibration_flat_frames:=1.5",), "calibration_flat_frames"),
])
def test_bad_parameters_are_refused_at_start(params, says):
    """A parameter value the capture cannot run on, or of the wrong type, is exit 2 naming it."""
    import subprocess
    args = [a for p in params for a in ("-p", p)]
    r = subprocess.run([sys.executable, "-m", "hand_skill_capture.capture_node", "--ros-args",
                        *args], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_a_calibration_file_out_of_physical_range_is_refused(tmp_path):
    """A camera file with fy twice fx stops the node at start (exit 2, says why)."""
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
    msg = Image()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = "camera_rgb_optical_frame"
    msg.encoding, msg.width, msg.height = encoding, width, height
    msg.step = width * {"rgb8": 3, "mono8": 1, "16UC1": 2}[encoding]
    msg.data = array.array("B", np.asarray(data, np.uint8).tobytes())
    return msg


def camera_info(w, h):
    info = CameraInfo()
    info.width, info.height = w, h
    info.k = [50.0, 0.0, 32.0, 0.0, 50.0, 24.0, 0.0, 0.0, 1.0]
    info.distortion_model = "plumb_bob"
    info.d = [0.0] * 5
    return info


@pytest.mark.timeout(300)  # the subject fixture and a node on a loaded machine
def test_bad_input_warns_and_publishes_nothing(subject_file, rt_node):
    """Each kind of bad camera input and an empty scene is warned about; nothing is published."""
    published = []
    for topic, msg_type in [("/hand/capture/human_joint_states", JointState),
                            ("/hand/joint_targets", JointTrajectory)]:
        rt_node.create_subscription(msg_type, topic, published.append, 10)
    rgb_pub = rt_node.create_publisher(Image, "/camera/rgb/image_raw", 10)
    depth_pub = rt_node.create_publisher(Image, "/camera/depth_registered/image_raw", 10)
    info_pub = rt_node.create_publisher(CameraInfo, "/camera/rgb/camera_info", 10)
    w, h = 64, 48
    good_rgb = np.zeros((h, w, 3), np.uint8)
    zero_depth = np.zeros((h, w, 2), np.uint8)
    some_depth = np.full((h, w), 750, "<u2").view(np.uint8)
    with capture(f"subject_file:={subject_file}", "retarget:=true") as cap:
        assert spin_until(rt_node, lambda: rgb_pub.get_subscription_count() > 0
                          and depth_pub.get_subscription_count() > 0
                          and info_pub.get_subscription_count() > 0, 60), cap.output[-2000:]

        def send_until(says, rgb, depth, sec, info=None):
            """Publish the pair (and the camera info) again until the node says `says`: the
            node reads images best effort, so one send may be lost."""
            rgb.header.stamp.sec = depth.header.stamp.sec = sec
            deadline = time.monotonic() + 30
            while says not in cap.output and time.monotonic() < deadline:
                if info is not None:
                    info_pub.publish(info)
                rgb_pub.publish(rgb)
                depth_pub.publish(depth)
                spin_until(rt_node, lambda: says in cap.output, 0.5)
            assert says in cap.output, cap.output[-2000:]

        send_until("no camera_info", image("rgb8", w, h, good_rgb),
                   image("16UC1", w, h, some_depth), 1)
        info = camera_info(w, h)
        send_until("encoding 'mono8'", image("mono8", w, h, np.zeros((h, w))),
                   image("16UC1", w, h, some_depth), 2, info)
        send_until("all zero", image("rgb8", w, h, good_rgb), image("16UC1", w, h, zero_depth),
                   3, info)
        send_until("differ", image("rgb8", w, h, good_rgb),
                   image("16UC1", w // 2, h, some_depth[:, : w]), 4, info)
        truncated = image("rgb8", w, h, good_rgb)
        truncated.data = truncated.data[:100]
        send_until("bytes, expected", truncated, image("16UC1", w, h, some_depth), 5, info)
        # a valid but empty scene: the node processed it and found no hand
        send_until("hand not found", image("rgb8", w, h, good_rgb),
                   image("16UC1", w, h, some_depth), 6, info)
        spin_until(rt_node, lambda: bool(published), 0.5)  # drain anything in flight
    assert "Traceback" not in cap.output, cap.output[-3000:]
    assert cap.proc.returncode == 0
    assert published == []


def test_help_and_a_bad_subject_file():
    """--help lists the parameters; a subject file that is not there is a one-line exit 2.
    (hand_bringup's config/capture.yaml is checked against the parameters there.)"""
    import subprocess
    r = subprocess.run([sys.executable, "-m", "hand_skill_capture.capture_node", "--help"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "retarget" in r.stdout and "subject_file" in r.stdout
    bad = subprocess.run([sys.executable, "-m", "hand_skill_capture.capture_node", "--ros-args",
                          "-p", "subject_file:=/nonexistent/subject.yaml"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr, bad.stderr


"""Each launch file of hand_bringup under the real `ros2 launch` of a ROS 2 Jazzy, after a
colcon build of ros2_ws (as .ci/colcon_check.sh does): it starts its nodes and they
publish, seen from a probe in this process. Skipped with the reason where no Jazzy is
available (HAND_REQUIRE_ROS2=1 makes that a failure)."""

from __future__ import annotations

from pathlib import Path

import pytest

from hand_runtime.testing import NodeProcess, wait_for
from launch_system import Probe, demonstrator_subject

ROOT = Path(__file__).resolve().parents[1]
JS = "sensor_msgs/msg/JointState"


@pytest.fixture(scope="module")
def probe():
    probe = Probe("ros2_launch_probe")
    for topic in ("/hand/joint_states", "/hand/controller/state",
                  "/hand/emulator/joint_states", "/hand/demonstrator/joint_states",
                  "/hand/capture/markers", "/hand/capture/human_joint_states",
                  "/hand/joint_targets"):
        probe.watch(topic, {"/hand/capture/markers": "visualization_msgs/msg/MarkerArray",
                            "/hand/joint_targets": "trajectory_msgs/msg/JointTrajectory"
                            }.get(topic, JS))
    yield probe.start()
    probe.close()


def _ros2_launch(env, file: str, *args: str) -> NodeProcess:
    return NodeProcess(["ros2", "launch", "hand_bringup", file, *args], env=env)


def _publishing(probe: Probe, launch: NodeProcess, topics: list[str], since: float,
                timeout: float = 90) -> None:
    ok = wait_for(lambda: all(len(probe.times(t, since)) > 5 for t in topics)
                  or launch.proc.poll() is not None, timeout)
    counts = {t: len(probe.times(t, since)) for t in topics}
    if not ok or launch.proc.poll() is not None:
        print(launch.output)
    assert ok and launch.proc.poll() is None, (counts, launch.output[-4000:])


def _stop(launch: NodeProcess) -> None:
    launch.stop(timeout=30)  # one SIGINT, as Ctrl-C (a second makes launch escalate)
    assert "Traceback" not in launch.output, launch.output[-4000:]


@pytest.fixture(scope="module")
def recorded_bag(ros2_env, probe, tmp_path_factory):
    """sim.launch.yaml under ros2 launch, recording: its bag feeds the replay test."""
    import time

    bag = tmp_path_factory.mktemp("ros2_sim") / "bag"
    since = time.monotonic()
    with _ros2_launch(ros2_env, "sim.launch.yaml", f"bag:={bag}") as launch:
        _publishing(probe, launch, ["/hand/joint_states", "/hand/controller/state"], since)
        time.sleep(2.0)  # some seconds of bag
        _stop(launch)
    assert "[hand_bag_recorder-3]" in launch.output or "recorder_node" in launch.output
    return bag


def test_sim_launch_under_ros2_launch_records_a_bag(recorded_bag):
    from rosbags.rosbag2 import Reader
    with Reader(recorded_bag) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
    assert topics.get("/hand/joint_states", 0) > 50, topics


def test_replay_launch_under_ros2_launch_plays_the_bag(ros2_env, probe, recorded_bag):
    import time

    since = time.monotonic()
    with _ros2_launch(ros2_env, "replay.launch.yaml", f"bag:={recorded_bag}", "drive:=false",
                      "topics:=/hand/joint_states", "loop:=true") as launch:
        _publishing(probe, launch, ["/hand/joint_states"], since)
        _stop(launch)


def test_hardware_launch_under_ros2_launch_drives_the_emulator(ros2_env, probe, tmp_path):
    import time

    since = time.monotonic()
    with _ros2_launch(ros2_env, "hardware.launch.yaml", "emulated:=true", "record:=false",
                      f"link:={tmp_path}/can0") as launch:
        _publishing(probe, launch, ["/hand/emulator/joint_states", "/hand/joint_states",
                                    "/hand/controller/state"], since)
        _stop(launch)


@pytest.fixture(scope="module")
def subject_file(tmp_path_factory):
    return demonstrator_subject(tmp_path_factory.mktemp("subject") / "subject.yaml")


def test_capture_launch_under_ros2_launch_retargets_the_demonstrator(ros2_env, probe,
                                                                     subject_file):
    import time

    since = time.monotonic()
    with _ros2_launch(ros2_env, "capture.launch.yaml", "record:=false", "grasp:=open_close",
                      f"subject:={subject_file}", "calibration_s:=0.0") as launch:
        _publishing(probe, launch, ["/hand/demonstrator/joint_states", "/hand/capture/markers",
                                    "/hand/capture/human_joint_states", "/hand/joint_targets",
                                    "/hand/joint_states", "/hand/controller/state"], since)
        _stop(launch)


def test_demo_launch_under_ros2_launch_records_without_images(ros2_env, probe, subject_file,
                                                             tmp_path):
    """make demo's per-grasp launch file: the includes with ros2 launch's (unscoped) launch
    configurations still leave its recorder on, and its exclude keeps images out."""
    import time

    from rosbags.rosbag2 import Reader

    bag = tmp_path / "bag"
    since = time.monotonic()
    with _ros2_launch(ros2_env, "demo.launch.yaml", f"subject:={subject_file}",
                      "calibration_s:=0.0", f"bag:={bag}") as launch:
        _publishing(probe, launch, ["/hand/demonstrator/joint_states",
                                    "/hand/capture/human_joint_states", "/hand/joint_states"],
                    since)
        time.sleep(2.0)  # some seconds of bag
        _stop(launch)
    with Reader(bag) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
    assert topics.get("/hand/joint_states", 0) > 50, topics
    assert topics.get("/hand/capture/human_joint_states", 0) > 5, topics
    assert not [t for t in topics if t.startswith("/camera/") or t.endswith("debug_image")]

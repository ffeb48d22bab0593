"""The capture launch with no subject skeleton (issue 11): `hand launch hand_bringup
capture.launch.yaml grasp:=cylindrical` calibrates the subject from the demonstrator's
calibration phase (flat, open hand, then finger motion) and then retargets, over DDS,
every node in its own process.

Oracle: the demonstrator's ground truth (/hand/demonstrator/joint_states), matched to the
capture's /hand/capture/human_joint_states by image stamp; the capture never sees it."""

from __future__ import annotations

import time

import numpy as np

from hand_runtime.testing import NodeProcess, wait_for
from launch_system import HAND, Probe

JS = "sensor_msgs/msg/JointState"
# The goal for the capture: joint RMS under 5 deg against the ground truth.
CAPTURE_RMS_DEG = 5.0
# From the demonstrator's first frame to the first joint target: its 6 s calibration
# phase, plus the capture's calibration fit (the brief: targets within ~15 s).
FIRST_TARGET_S = 15.0
SETTLE_S = 1.0   # after the first target: the joint filter settles onto the new skeleton
WINDOW_S = 5.5   # then a whole grasp cycle (5 s at speed 1) is compared


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_capture_launch_without_subject_calibrates_then_tracks_the_truth():
    probe = Probe("capture_calibration_probe")
    for topic in ("/hand/demonstrator/joint_states", "/hand/capture/human_joint_states"):
        probe.watch(topic, JS, keep=True)
    probe.watch("/hand/joint_targets", "trajectory_msgs/msg/JointTrajectory", keep=True)
    probe.start()
    try:
        with NodeProcess([HAND, "launch", "hand_bringup", "capture.launch.yaml",
                          "grasp:=cylindrical", "sim:=false", "record:=false"]) as launch:
            ok = wait_for(lambda: probe.times("/hand/joint_targets")
                          or launch.proc.poll() is not None, 60)
            assert ok and launch.proc.poll() is None, launch.output[-4000:]
            # the demonstrator's clock: its first frame seen by the capture's subscription
            first_truth = probe.times("/hand/demonstrator/joint_states")[0]
            first_target = probe.times("/hand/joint_targets")[0]
            assert "calibration phase" in launch.output, launch.output[-4000:]
            time.sleep(SETTLE_S + WINDOW_S)
            launch.stop(timeout=20)
        assert "Traceback" not in launch.output, launch.output[-4000:]
        # the frame that completes the calibration has no estimate: not a lost hand
        after = launch.output.split("subject calibrated", 1)[-1].splitlines()[:3]
        assert not any("hand not found" in line for line in after), after
    finally:
        probe.close()
    to_target = first_target - first_truth
    print(f"first joint target {to_target:.1f} s after the demonstrator's first frame")
    assert to_target < FIRST_TARGET_S, launch.output[-4000:]

    truth = {_stamp(m): m for m in probe.messages("/hand/demonstrator/joint_states")}
    since = first_target + SETTLE_S
    pairs = [(truth[_stamp(m)], m) for t, m in zip(probe.times("/hand/capture/human_joint_states"),
                                                  probe.messages("/hand/capture/human_joint_states"))
             if t >= since and _stamp(m) in truth]
    assert len(pairs) > 30, f"{len(pairs)} capture frames matched to the truth by stamp"
    names = list(pairs[0][1].name)
    index = {n: i for i, n in enumerate(pairs[0][0].name)}
    assert set(names) <= set(index), (names, list(index))
    err = np.array([[c.position[k] - t.position[index[n]] for k, n in enumerate(names)]
                    for t, c in pairs])
    # the grasp really happened within the window (a still hand would compare nothing):
    # every PIP closes by more than 0.4 rad onto the bottle
    flex = np.array([[t.position[index[n]] for n in names if n.endswith("_pip")]
                     for t, _ in pairs])
    assert np.ptp(flex, axis=0).min() > 0.4, np.ptp(flex, axis=0)
    rms = float(np.rad2deg(np.sqrt(np.mean(err**2))))
    worst = np.rad2deg(np.sqrt(np.mean(err**2, axis=0)))
    print(f"capture vs truth over {len(pairs)} frames: {rms:.2f} deg RMS, worst "
          f"{names[int(np.argmax(worst))]} {worst.max():.2f} deg")
    assert rms < CAPTURE_RMS_DEG, dict(zip(names, worst.round(1)))

"""End to end over DDS (issue 11): the demonstrator's cylindrical grasp, seen by the
capture node in its camera images, retargeted to /hand/joint_targets, tracked by the
controller on the simulated hand: `hand launch hand_bringup capture.launch.yaml`, every
node in its own process, observed from a probe in this one.

The oracle is independent of the images: the demonstrator's ground truth
(/hand/demonstrator/joint_states) run through the retargeting core here. What the
capture node published is not used, except by the test of its own targets."""

from __future__ import annotations

import time

import numpy as np
import pytest

from hand_runtime.testing import NodeProcess, wait_for
from hand_skill_capture.capture_pipeline import JOINT_NAMES as HUMAN_JOINTS
from hand_skill_capture.retarget import Retargeter
from launch_system import HAND, Probe, demonstrator_subject

JS = "sensor_msgs/msg/JointState"
FINGERS = ("thumb", "index", "middle", "ring", "little")
PERIOD_S = 5.0  # one demonstrator grasp cycle at speed 1 (hand_sim.grasp_trajectories)
# Onset: a finger's flexion has covered this fraction of its way from the preshape to the
# closed posture (early enough to be the start of the closing, late enough to clear noise).
ONSET_FRACTION = 0.25
# The camera sees the hand 30 times a second: fingers whose true onsets lie closer than
# one frame period cannot be ordered from its images.
FRAME_S = 1.0 / 30.0
# Final posture tolerance per robot flexion joint, rad: the capture's joint error (its
# tests hold the cylindrical grasp under 5 deg RMS against the same ground truth) plus the
# controller's steady tracking error (hand_control's closed-loop test: a step settles to
# under 0.02 rad).
POSTURE_TOL = np.deg2rad(5.0) + 0.02
# The capture's part of that: its joint error over the hold (the capture tests hold every
# grasp under 5 deg RMS over all joints, hidden ones as estimated).
CAPTURE_TOL = np.deg2rad(5.0)
# The robot can hold this posture because the retargeting's DIP scale (0.6, in
# hand_skill_capture/config/retarget_pupin.yaml) keeps it within what pull-only cables can hold;
# at scale 1.0 the PIP flexor would have to push and the robot settled 7-10 deg short on
# the DIPs (hand_control's test_closed_postures solves the tensions from the sim's model).
CLOSES_RAD = 0.3  # a finger whose summed flexion changes less than this does not close


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One launched capture system; returns what the probe saw over a bit more than one
    grasp cycle once the robot was being driven."""
    subject = demonstrator_subject(tmp_path_factory.mktemp("subject") / "subject.yaml")
    probe = Probe("capture_to_robot_probe")
    probe.watch("/hand/demonstrator/joint_states", JS, keep=True)
    probe.watch("/hand/joint_states", JS, keep=True)
    probe.watch("/hand/joint_targets", "trajectory_msgs/msg/JointTrajectory", keep=True)
    probe.start()
    try:
        with NodeProcess([HAND, "launch", "hand_bringup", "capture.launch.yaml",
                          "grasp:=cylindrical", "record:=false",
                          f"subject:={subject}", "calibration_s:=0.0"]) as launch:
            ok = wait_for(lambda: len(probe.times("/hand/joint_targets")) > 10
                          and len(probe.times("/hand/joint_states")) > 50
                          or launch.proc.poll() is not None, 60)
            assert ok and launch.proc.poll() is None, launch.output[-4000:]
            since = time.monotonic()
            time.sleep(PERIOD_S + 2.5)  # a whole cycle, wherever it starts, plus the lag
            until = time.monotonic()
            out = {"truth": _series(probe, "/hand/demonstrator/joint_states", since, until),
                   "robot": _series(probe, "/hand/joint_states", since, until),
                   "targets": len(probe.times("/hand/joint_targets", since)) / (until - since),
                   "target_series": _target_series(probe, since, until)}
            launch.stop(timeout=20)
        assert "Traceback" not in launch.output, launch.output[-4000:]
    finally:
        probe.close()
    return out


def _series(probe: Probe, topic: str, since: float, until: float):
    """(arrival times, {joint name: positions}) of a JointState topic in [since, until]."""
    pairs = [(t, m) for t, m in zip(probe.times(topic), probe.messages(topic))
             if since <= t <= until]
    assert len(pairs) > 20, (topic, len(pairs))
    names = list(pairs[0][1].name)
    q = np.array([m.position for _, m in pairs])
    return np.array([t for t, _ in pairs]), dict(zip(names, q.T))


def _target_series(probe: Probe, since: float, until: float):
    """(arrival times, {joint name: positions}) of the capture's /hand/joint_targets."""
    pairs = [(t, m) for t, m in zip(probe.times("/hand/joint_targets"),
                                    probe.messages("/hand/joint_targets"))
             if since <= t <= until and m.points]
    if not pairs:
        return np.zeros(0), {}
    q = np.array([m.points[0].positions for _, m in pairs])
    return np.array([t for t, _ in pairs]), dict(zip(pairs[0][1].joint_names, q.T))


def _retargeted_truth(truth):
    """The demonstrator's true human joints through the retargeting core (the config the
    launched capture node reads): robot joint targets over time."""
    times, joints = truth
    human = np.stack([joints[n] for n in HUMAN_JOINTS], axis=1)
    retarget = Retargeter.from_yaml()
    robot = np.array([retarget(h).positions for h in human])
    return times, dict(zip(retarget.joint_names, robot.T))


def _flexion(joints: dict, finger: str) -> np.ndarray:
    return sum(v for n, v in joints.items()
               if n.startswith(f"{finger}_") and n.rsplit("_", 1)[1] in ("mcp", "pip", "dip"))


def _closing(times: np.ndarray, joints: dict) -> dict:
    """The first full closing of the truth in the window: per finger its preshape and
    closed flexion levels and its onset time; plus the hold interval (all fingers closed)."""
    flex = {f: _flexion(joints, f) for f in FINGERS}
    levels = {f: (v.min(), v.max()) for f, v in flex.items()}
    # the fingers that close (the bottle stops the demonstrator's thumb almost at once)
    levels = {f: (lo, hi) for f, (lo, hi) in levels.items() if hi - lo > CLOSES_RAD}
    assert {"index", "middle", "ring", "little"} <= set(levels), levels
    closed = np.all([flex[f] > hi - 1e-6 for f, (lo, hi) in levels.items()], axis=0)
    # hold: a run of all-closed samples that starts after an open one and ends inside the
    # window, with every finger's onset before it inside the window too
    for start in (i for i in range(1, len(closed)) if closed[i] and not closed[i - 1]):
        end = next((i for i in range(start, len(closed)) if not closed[i]), None)
        if end is None:
            break
        onset = {}
        for f, (lo, hi) in levels.items():
            level = lo + ONSET_FRACTION * (hi - lo)
            above = flex[f][:start] > level
            i = next((k for k in range(start - 1, 0, -1) if above[k] and not above[k - 1]),
                     None)
            if i is not None:
                onset[f] = _crossing(times, flex[f], i, level)
        if len(onset) == len(levels):
            return {"levels": levels, "onset": onset, "hold": (times[start], times[end - 1])}
    raise AssertionError("no whole closing and hold in the recorded window")


def _crossing(times: np.ndarray, values: np.ndarray, i: int, level: float) -> float:
    """Time at which values rise through level between samples i-1 and i (linear)."""
    v0, v1 = values[i - 1], values[i]
    return float(times[i - 1] + (level - v0) / (v1 - v0) * (times[i] - times[i - 1]))


def _onset_after(times: np.ndarray, values: np.ndarray, level: float,
                 after: float) -> float | None:
    """When values first rise through level after ``after``; None if they never do."""
    above = values > level
    i = next((k for k in range(1, len(values))
              if times[k] >= after and above[k] and not above[k - 1]), None)
    return None if i is None else _crossing(times, values, i, level)


def test_robot_fingers_close_in_the_demonstrators_order(recorded):
    truth = _closing(*_retargeted_truth(recorded["truth"]))
    robot_onset = _robot_onsets(recorded, truth)
    closing = list(truth["levels"])
    index0 = truth["onset"]["index"]
    print("onset, ms after the index's true onset (truth / robot; None: never):",
          {f: (round(1e3 * (truth["onset"][f] - index0)),
               None if robot_onset[f] is None else round(1e3 * (robot_onset[f] - index0)))
           for f in closing}, f"targets at {recorded['targets']:.1f} Hz")
    # the robot follows the demonstrator, it does not anticipate or wander off: each finger
    # starts closing after its true onset and within 2 s of it, under half the 5 s grasp
    # cycle, so it follows this closing and not the next (on rclpy the lag was 0.17-0.37 s
    # on a quiet machine, 0.6-1.16 s in loaded runs; how fast is bench material, this
    # proves the order and that every finger follows)
    lag = {f: None if robot_onset[f] is None else robot_onset[f] - truth["onset"][f]
           for f in closing}
    assert all(v is not None and 0.0 < v < 2.0 for v in lag.values()), lag
    # closing order: of every pair of fingers the camera surely tells apart (onsets more than
    # two frames apart: each is seen to within a frame), the later one never starts a frame
    # or more before the earlier (index and middle, 34 ms apart, swapped by 0.3-35 ms in
    # runs on rclpy; issue 26). Among the four long fingers only: they share one tendon
    # layout, so a swap there is the capture-to-robot path's; the thumb's own mechanism
    # answers faster under load (it started 63 ms before the index, 83 ms after it in the
    # truth, in a loaded run) and is held to its lag above.
    long_fingers = [f for f in closing if f != "thumb"]
    for a in long_fingers:
        for b in long_fingers:
            if truth["onset"][b] - truth["onset"][a] > 2 * FRAME_S:
                assert robot_onset[a] < robot_onset[b] + FRAME_S, \
                    (a, b, truth["onset"], robot_onset)


def _robot_onsets(recorded, truth) -> dict:
    """Per closing finger: when the robot's flexion first crosses the truth's onset level,
    from 0.3 s before the true onset (None: never)."""
    robot_t, robot_q = recorded["robot"]
    onsets = {}
    for f, (lo, hi) in truth["levels"].items():
        level = lo + ONSET_FRACTION * (hi - lo)
        onsets[f] = _onset_after(robot_t, _flexion(robot_q, f), level, truth["onset"][f] - 0.3)
    return onsets


def _hold_errors(times, target, hold, series_t, series_q) -> dict:
    """Per robot flexion joint: mean of a series over the last half second of the hold
    minus the retargeted truth's mean over the same interval, rad."""
    in_hold = (series_t >= hold[1] - 0.5) & (series_t <= hold[1])
    truth_in_hold = (times >= hold[1] - 0.5) & (times <= hold[1])
    assert in_hold.sum() > 5, in_hold.sum()
    return {name: float(np.mean(series_q[name][in_hold]) - np.mean(target[name][truth_in_hold]))
            for name in target
            if name.split("_", 1)[0] in FINGERS and name.rsplit("_", 1)[1] in ("mcp", "pip", "dip")}


def test_capture_targets_match_the_retargeted_grasp(recorded):
    """What the capture sends the robot while the demonstrator holds the bottle: every
    flexion joint within the capture's tolerance of the truth through the same core."""
    times, target = _retargeted_truth(recorded["truth"])
    hold = _closing(times, target)["hold"]
    errors = _hold_errors(times, target, hold, *recorded["target_series"])
    print("capture target error in the hold, deg:",
          {n: round(np.rad2deg(e), 1) for n, e in errors.items()})
    bad = {n: round(np.rad2deg(e), 1) for n, e in errors.items() if abs(e) > CAPTURE_TOL}
    assert not bad, (f"beyond {np.rad2deg(CAPTURE_TOL):.1f} deg", bad)


def test_robot_final_posture_matches_the_retargeted_grasp(recorded):
    times, target = _retargeted_truth(recorded["truth"])
    closing = _closing(times, target)
    hold = closing["hold"]
    assert hold[1] - hold[0] > 0.9, hold  # the hold lasts 1.2 s
    # the last half of the robot's own hold: the truth's, shifted by how far the robot
    # follows behind (median onset lag; 0.3 s quiet, over 1 s loaded), so the robot has
    # had 0.6 s to settle whatever the machine's load
    onsets = _robot_onsets(recorded, closing)
    lags = [onsets[f] - closing["onset"][f] for f in onsets if onsets[f] is not None]
    assert lags, onsets
    lag = max(0.0, float(np.median(lags)))
    robot_t, robot_q = recorded["robot"]
    in_hold = (robot_t >= hold[1] - 0.5 + lag) & (robot_t <= hold[1] + lag)
    truth_in_hold = (times >= hold[1] - 0.5) & (times <= hold[1])
    assert in_hold.sum() > 10
    errors = {}
    for name in target:
        if name.split("_", 1)[0] in FINGERS and name.rsplit("_", 1)[1] in ("mcp", "pip", "dip"):
            errors[name] = float(np.mean(robot_q[name][in_hold])
                                 - np.mean(target[name][truth_in_hold]))
    print("final posture error, deg:", {n: round(np.rad2deg(e), 1) for n, e in errors.items()})
    # diagnosis (not asserted): how much of it the capture's targets already carry
    target_t, target_q = recorded["target_series"]
    in_hold_t = (target_t >= hold[1] - 0.5) & (target_t <= hold[1])
    if in_hold_t.any():
        print("  of which the capture's targets, deg:",
              {n: round(np.rad2deg(np.mean(target_q[n][in_hold_t])
                                   - np.mean(target[n][truth_in_hold])), 1) for n in errors})
    bad = {n: round(np.rad2deg(e), 1) for n, e in errors.items() if abs(e) > POSTURE_TOL}
    assert not bad, (f"beyond {np.rad2deg(POSTURE_TOL):.1f} deg", bad)

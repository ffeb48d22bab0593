"""What one demo phase's bag says: capture error, tracking, tension, and whether it held.

Plain functions over a recorded MCAP bag (hand_bag's reader, rosbags' CDR decoder); no
middleware. Every number comes from the recorded messages:

* capture error: the capture node's human joint angles (capture/human_joint_states) and
  marker points (capture/markers) against the demonstrator's ground truth
  (demonstrator/joint_states, demonstrator/markers), matched by image stamp;
* joint tracking: the robot's /hand/joint_states against the latest /hand/joint_targets
  the controller had received (bag time), clamped to the joint limits as the controller
  clamps them;
* peak tendon tension on /hand/tendon_forces against the hand's rated tension;
* the grasp: hand_sim.grasp_evaluation over /tf and the fingertip wrenches for the
  RELEASE_WINDOW_S after the sim's presenter let the object go (held: it moved < 5 mm
  relative to the palm, >= 3 fingertips with the thumb on it at the end), and the state
  at the end of that window (for the render and MuJoCo's own contact check).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hand_sim.grasp_evaluation import (GraspResult, evaluate_messages, tf_transforms,
                                       world_poses)

NS = "/hand"
# s of sim time after the presenter's release over which "held" is judged (chosen: a
# dropped or slipping object is well past 5 mm by then; the open hand drops the sphere
# ~13 mm in 0.5 s and ~350 mm in 2 s).
RELEASE_WINDOW_S = 2.0


@dataclass
class HoldState:
    """The recorded state at one instant: robot joints and the object's world pose."""

    time: float  # s, sim time
    joint_names: list[str]
    joint_positions: np.ndarray
    object_position: np.ndarray | None  # m, world
    object_quat_xyzw: np.ndarray | None


@dataclass
class PhaseReport:
    grasp: str
    scene: str
    bag: Path
    truth_frames: int = 0
    capture_frames: int = 0  # capture estimates matched to a true frame
    capture_joint_rms_deg: float | None = None
    capture_marker_mm: float | None = None  # mean marker point error
    targets: int = 0
    tracking_rms_rad: float | None = None
    tracking_worst: tuple[str, float] | None = None  # joint, RMS rad
    peak_tension: float | None = None
    peak_tendon: str = ""
    rated_tension: float = 0.0
    release_time: float | None = None  # s, sim time the presenter let the object go
    grasp_result: GraspResult | None = None
    hold: HoldState | None = None
    notes: list[str] = field(default_factory=list)


def _stamp(msg: Any) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def capture_error(truth: list[Any], capture: list[Any]) -> tuple[int, float | None]:
    """(matched frames, joint RMS in deg) of capture joint states against the truth."""
    by_stamp = {_stamp(m): m for m in truth}
    errors = []
    for est in capture:
        true = by_stamp.get(_stamp(est))
        if true is None:
            continue
        q = dict(zip(true.name, true.position))
        errors.append([est.position[i] - q[n] for i, n in enumerate(est.name) if n in q])
    if not errors:
        return 0, None
    return len(errors), float(np.degrees(np.sqrt(np.mean(np.square(errors)))))


def marker_error(truth: list[Any], capture: list[Any]) -> float | None:
    """Mean distance, mm, of the captured marker points from the true ones (by name)."""
    by_stamp = {}
    for arr in truth:
        if arr.markers:
            by_stamp[_stamp(arr.markers[0])] = {m.text: m.pose.position for m in arr.markers}
    dists = []
    for arr in capture:
        if not arr.markers:
            continue
        true = by_stamp.get(_stamp(arr.markers[0]))
        if true is None:
            continue
        for m in arr.markers:
            p, t = m.pose.position, true.get(m.text)
            if t is not None:
                d = np.linalg.norm([p.x - t.x, p.y - t.y, p.z - t.z])
                if np.isfinite(d):
                    dists.append(d)
    return 1000.0 * float(np.mean(dists)) if dists else None


def tracking_error(times: np.ndarray, states: list[Any], target_times: np.ndarray,
                   targets: list[Any], limits: dict[str, tuple[float, float]]
                   ) -> tuple[float | None, tuple[str, float] | None]:
    """RMS, rad, of joint positions minus the latest target (from the first target on);
    and the worst joint with its RMS."""
    if not targets or not states:
        return None, None
    order = np.argsort(target_times, kind="stable")
    target_times = np.asarray(target_times)[order]
    targets = [targets[i] for i in order]
    sq: dict[str, list[float]] = {}
    for t, js in zip(times, states):
        k = int(np.searchsorted(target_times, t, side="right")) - 1
        if k < 0 or not targets[k].points:
            continue
        goal = targets[k]
        q = dict(zip(js.name, js.position))
        for name, value in zip(goal.joint_names, goal.points[-1].positions):
            if name in q:
                lo, hi = limits.get(name, (-np.inf, np.inf))
                sq.setdefault(name, []).append((q[name] - min(max(value, lo), hi)) ** 2)
    if not sq:
        return None, None
    everything = np.concatenate([np.asarray(v) for v in sq.values()])
    worst = max(sq, key=lambda n: np.mean(sq[n]))
    return float(np.sqrt(everything.mean())), (worst, float(np.sqrt(np.mean(sq[worst]))))


def hold_state(t: float, js_times: np.ndarray, states: list[Any], tf_times: np.ndarray,
               tfs: list[Any], object_frame: str | None) -> HoldState:
    """The recorded joint state and object pose nearest (at or before) sim time t."""
    i = max(0, int(np.searchsorted(js_times, t, side="right")) - 1)
    js = states[i]
    pos = quat = None
    if object_frame and tfs:
        k = max(0, int(np.searchsorted(tf_times, t, side="right")) - 1)
        # /tf carries every moving frame in each message (hand_sim publishes them together)
        frames = tf_transforms(tfs[k])
        poses = world_poses(frames)
        if object_frame in poses:
            pos, rot = poses[object_frame]
            quat = frames[object_frame][2]  # the object's parent is the world
            if frames[object_frame][0] != "world":
                from scipy.spatial.transform import Rotation
                quat = Rotation.from_matrix(rot).as_quat()
    return HoldState(float(js_times[i]), list(js.name), np.asarray(js.position, float), pos,
                     None if quat is None else np.asarray(quat, float))


def analyse(bag: Path, grasp: str, scene: str, object_frame: str | None, hand: Any,
            release_time: float | None = None) -> PhaseReport:
    """Read one phase's bag and work out its report; `release_time`: sim time the
    presenter let the object go (None: it never did, and "held" is not judged)."""
    from hand_bag.bag_plot import BagSeries

    series = BagSeries(bag)
    report = PhaseReport(grasp, scene, bag, rated_tension=float(hand.rated_tension),
                         release_time=release_time)
    topics = set(series.reader.topics)

    def read(topic: str) -> tuple[np.ndarray, list[Any]]:
        if topic not in topics:
            return np.zeros(0), []
        t, msgs = series.messages(topic)
        return t, msgs

    # sim time of a message: its stamp where it has one (bag log time is the recorder's
    # wall receive time)
    _, truth = read(f"{NS}/demonstrator/joint_states")
    _, est = read(f"{NS}/capture/human_joint_states")
    report.truth_frames = len(truth)
    report.capture_frames, report.capture_joint_rms_deg = capture_error(truth, est)
    _, true_markers = read(f"{NS}/demonstrator/markers")
    _, est_markers = read(f"{NS}/capture/markers")
    report.capture_marker_mm = marker_error(true_markers, est_markers)
    if not est:
        report.notes.append("the capture node published no joint estimates")

    js_t, states = read(f"{NS}/joint_states")
    tg_t, goals = read(f"{NS}/joint_targets")
    report.targets = len(goals)
    limits = {n: (float(lo), float(hi)) for n, (lo, hi) in zip(hand.joint_names,
                                                               hand.joint_limits)}
    report.tracking_rms_rad, report.tracking_worst = tracking_error(js_t, states, tg_t, goals,
                                                                    limits)
    if not goals:
        report.notes.append("no /hand/joint_targets reached the controller: the robot "
                            "held its start posture")

    _, tendons = read(f"{NS}/tendon_forces")
    if tendons:
        effort = np.array([m.effort for m in tendons])
        i, j = np.unravel_index(int(np.argmax(effort)), effort.shape)
        report.peak_tension = float(effort[i, j])
        report.peak_tendon = str(tendons[i].name[j])

    tf_t, tfs = read("/tf")
    if object_frame and states and release_time is None:
        report.notes.append(f"the sim never released the {scene}: 'held' is not judged")
    if object_frame and states and release_time is not None:
        wrenches = {f: read(f"{NS}/{f}/tip_wrench")[1] for f in hand.finger_names}
        result = evaluate_messages(tfs, wrenches, hand.finger_names, object_frame=object_frame,
                                   start=release_time, window=RELEASE_WINDOW_S)
        report.grasp_result = result
        # the state the verdict was reached in: the end of the window after the release
        when = (result.first_contact + result.covered if result.first_contact is not None
                else None)
        stamps = np.array([_stamp(m) * 1e-9 for m in states])
        tf_stamps = np.array([_stamp(m.transforms[0]) * 1e-9 if m.transforms else 0.0
                              for m in tfs])
        report.hold = hold_state(stamps[-1] if when is None else when, stamps, states,
                                 tf_stamps, tfs, object_frame)
    elif states:
        stamps = np.array([_stamp(m) * 1e-9 for m in states])
        report.hold = hold_state(stamps[-1], stamps, states, np.zeros(0), [], None)
    return report

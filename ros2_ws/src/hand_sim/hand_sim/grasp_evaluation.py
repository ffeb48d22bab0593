"""Did the grasp hold? The object's motion relative to the palm after the first fingertip
contact, and which fingertips press on it with what force.

Plain numpy, no middleware: the simulator tests feed it from ``HandSimulation``, the demo
feeds it from /tf and the fingertip wrench topics (``world_poses`` chains /tf).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

TOUCH_FORCE = 0.1  # N: a fingertip presses on the object (contact noise is far below)
HOLD_MOTION = 0.005  # m: "held" = moved less than 5 mm relative to the palm
HOLD_WINDOW = 3.0  # s after the first contact
SAMPLE_SLACK = 0.05  # s: the window counts as observed if samples reach within this of its end


@dataclass
class GraspResult:
    first_contact: float | None  # s, first fingertip pressing on the object (window start)
    covered: float  # s of the window after first contact that was observed
    moved: float  # m, largest object displacement relative to the palm in that window
    tip_forces: dict[str, float]  # finger -> N at the last sample
    window: float = HOLD_WINDOW
    motion_limit: float = HOLD_MOTION
    touching: list[str] = field(default_factory=list)  # fingers pressing at the end
    since: str = ""  # what started the window: "" the first fingertip contact, or an event

    @property
    def watched(self) -> bool:
        """The whole window was observed (samples reach within SAMPLE_SLACK of its end)."""
        return self.first_contact is not None and self.covered >= self.window - SAMPLE_SLACK

    @property
    def holds(self) -> bool:
        """Held: observed for the whole window, moved < 5 mm, >= 3 tips incl. the thumb."""
        return (self.watched
                and self.moved < self.motion_limit and len(self.touching) >= 3
                and "thumb" in self.touching)

    def lines(self) -> list[str]:
        if self.first_contact is None:
            return ([f"no sample of the object after the {self.since}"] if self.since
                    else ["no fingertip touched the object"])
        forces = ", ".join(f"{f} {self.tip_forces[f]:.1f} N" for f in self.touching) or "none"
        began = (f"{self.since} at t = {self.first_contact:.2f} s" if self.since else
                 f"first fingertip contact at t = {self.first_contact:.2f} s")
        return [f"{began}; over the next "
                f"{self.covered:.1f} s the object moved {1000 * self.moved:.1f} mm relative to "
                f"the palm (held: < {1000 * self.motion_limit:.0f} mm)",
                f"fingertips pressing on it at the end: {forces}",
                f"grasp {'HOLDS' if self.holds else 'does NOT hold'} (>= 3 fingertips with "
                f"the thumb, < {1000 * self.motion_limit:.0f} mm for {self.window:g} s"
                f"{' after the ' + self.since if self.since else ''})"]


class GraspEvaluation:
    """Feed samples in time order: ``add(t, object position in the palm frame, forces)``.

    The window starts at the first fingertip contact; or, given ``start`` (an event such
    as the presenter's release, named by ``since``), at the first sample at or after it,
    touched or not: "does it stay in the hand once it is let go"."""

    def __init__(self, finger_names: list[str], window: float = HOLD_WINDOW,
                 touch_force: float = TOUCH_FORCE, start: float | None = None,
                 since: str = "release") -> None:
        self.fingers = list(finger_names)
        self.window = window
        self.touch_force = touch_force
        self.start = start
        self.since = since if start is not None else ""
        self.first_contact: float | None = None
        self._ref: np.ndarray | None = None
        self._moved = 0.0
        self._last_t = 0.0
        self._forces = np.zeros(len(self.fingers))

    def add(self, t: float, object_in_palm: np.ndarray, tip_forces: np.ndarray) -> None:
        forces = np.asarray(tip_forces, dtype=float)
        pos = np.asarray(object_in_palm, dtype=float)
        if self.first_contact is None:
            if self.start is not None:
                if t < self.start - 1e-9:
                    return
                self.first_contact, self._ref = t, pos.copy()
            elif np.any(forces > self.touch_force):
                self.first_contact, self._ref = t, pos.copy()
            else:
                return
        if t <= self.first_contact + self.window + 1e-9:
            assert self._ref is not None
            self._moved = max(self._moved, float(np.linalg.norm(pos - self._ref)))
            self._last_t = t
            self._forces = forces

    def result(self) -> GraspResult:
        covered = 0.0 if self.first_contact is None else self._last_t - self.first_contact
        forces = {f: float(v) for f, v in zip(self.fingers, self._forces)}
        touching = [f for f, v in forces.items() if v > self.touch_force]
        return GraspResult(self.first_contact, covered, self._moved, forces, self.window,
                           touching=touching, since=self.since)


def in_frame(position: np.ndarray, frame_pos: np.ndarray, frame_rot: np.ndarray) -> np.ndarray:
    """A world point in a frame given by its world position and 3x3 rotation."""
    return np.asarray(frame_rot).T @ (np.asarray(position) - np.asarray(frame_pos))


def _quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    n = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def world_poses(transforms: dict[str, tuple[str, np.ndarray, np.ndarray]],
                root: str = "world") -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Chain /tf: child -> (parent, translation xyz, quaternion xyzw) to world poses."""
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {root: (np.zeros(3), np.eye(3))}

    def resolve(frame: str, depth: int = 0) -> tuple[np.ndarray, np.ndarray] | None:
        if frame in out:
            return out[frame]
        if frame not in transforms or depth > 64:
            return None
        parent, trans, quat = transforms[frame]
        base = resolve(parent, depth + 1)
        if base is None:
            return None
        pos, rot = base
        pose = (pos + rot @ np.asarray(trans, dtype=float), rot @ _quat_matrix(*quat))
        out[frame] = pose
        return pose

    for frame in transforms:
        resolve(frame)
    return out


def _seconds(stamp: Any) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def tf_transforms(msg: Any) -> dict[str, tuple[str, np.ndarray, np.ndarray]]:
    """A tf2_msgs/TFMessage as child -> (parent, translation, quaternion xyzw)."""
    out = {}
    for t in msg.transforms:
        tr, q = t.transform.translation, t.transform.rotation
        out[t.child_frame_id] = (t.header.frame_id, np.array([tr.x, tr.y, tr.z]),
                                 np.array([q.x, q.y, q.z, q.w]))
    return out


def evaluate_messages(tf_messages: Sequence[Any], wrenches: dict[str, Sequence[Any]],
                      finger_names: Sequence[str], object_frame: str = "sphere",
                      palm_frame: str = "palm", start: float | None = None,
                      window: float = HOLD_WINDOW, since: str = "release") -> GraspResult:
    """GraspResult from recorded /tf and /<finger>/tip_wrench messages (any order).

    The object's position relative to the palm comes from chaining /tf; the fingertip
    forces are the tip_wrench force magnitudes at the same stamp (tip_wrench is contact
    with anything but the hand; near the object that is the object). ``start``: judge
    the ``window`` s from that sim time (e.g. the presenter's release) instead of from
    the first fingertip contact.
    """
    by_stamp: dict[int, dict[str, float]] = {}
    for finger, msgs in wrenches.items():
        for m in msgs:
            f = m.wrench.force
            key = round(_seconds(m.header.stamp) * 1e6)
            by_stamp.setdefault(key, {})[finger] = float(np.linalg.norm([f.x, f.y, f.z]))
    ev = GraspEvaluation(list(finger_names), window=window, start=start, since=since)
    samples = []
    for msg in tf_messages:
        if not msg.transforms:
            continue
        key = round(_seconds(msg.transforms[0].header.stamp) * 1e6)
        forces = by_stamp.get(key)
        if forces is None or len(forces) < len(finger_names):
            continue
        poses = world_poses(tf_transforms(msg))
        if object_frame not in poses or palm_frame not in poses:
            continue
        rel = in_frame(poses[object_frame][0], *poses[palm_frame])
        samples.append((key, rel, np.array([forces[f] for f in finger_names])))
    for key, rel, forces in sorted(samples, key=lambda s: s[0]):
        ev.add(key * 1e-6, rel, forces)
    return ev.result()

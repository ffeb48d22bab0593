"""The human demonstrator: the human22 hand posed along a grasp trajectory, seen by a
simulated Kinect, with the ground truth (joints, 22 marker points) of every frame.

No middleware here: `demonstrator_node.py` publishes what `Demonstrator.frame(t)` returns.
The hand is posed kinematically (qpos set, mj_kinematics): a demonstrator is shown, not
simulated, and its joints follow the trajectory exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np

from hand_description import HandModel, load_hand
from hand_sim.demonstrator_scene import MARKER_GROUP, STATIC_GROUP, HeldObject, build_scene
from hand_sim.grasp_trajectories import (REST, CalibrationTrajectory, Grasp, GraspTrajectory,
                                         grasp_by_name, posture)
from hand_sim.kinect import KinectDepthNoise, KinectIntrinsics, SimulatedKinect, camera_pose

# seed 003_9124894946db046b: "distance approximately 70 to 80 cm from Kinect sensor".
DEFAULT_DISTANCE = 0.75
DRIFT_PERIOD = 9.0  # s, one lap of the drift figure (chosen: a slow, wandering hand)


@dataclass
class Frame:
    """One camera frame and its ground truth, all at time `t` (s)."""

    t: float
    joint_positions: np.ndarray   # (22,) rad, hand.joint_names order
    joint_velocities: np.ndarray  # (22,) rad/s
    rgb: np.ndarray               # (H, W, 3) uint8
    depth_mm: np.ndarray          # (H, W) uint16, 0 = no value (what a Kinect gives)
    true_depth: np.ndarray        # (H, W) float32 m, inf = nothing (before the noise model)
    markers: np.ndarray           # (22, 3) m, marker points in the camera optical frame


def close_on_object(model: mujoco.MjModel, data: mujoco.MjData, hand: HandModel,
                    object_geom: str, start: np.ndarray, target: np.ndarray,
                    fingers: tuple[str, ...], clearance: float = 0.0005) -> np.ndarray:
    """Move each finger in `fingers` from start toward target and stop where it first
    touches the object (signed distance <= clearance); the other joints go to target."""
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, object_geom)
    if gid < 0:
        raise ValueError(f"scene has no geom '{object_geom}'")
    out = target.copy()
    for finger in fingers:
        idx = [i for i, n in enumerate(hand.joint_names) if n.startswith(f"{finger}_")]
        geoms = [g for g in range(model.ngeom)
                 if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "").startswith(
                     f"{finger}_") and model.geom_group[g] != MARKER_GROUP
                 and "knuckle" not in mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)]

        def gap(s: float) -> float:
            q = out.copy()
            q[idx] = start[idx] + s * (target[idx] - start[idx])
            data.qpos[hand.qpos_index] = q
            mujoco.mj_kinematics(model, data)
            return min(mujoco.mj_geomDistance(model, data, g, gid, 0.2, None) for g in geoms)

        # First contact along the path: coarse samples (a finger may pass through a thin
        # object between two samples' worth of travel only if it is < 1/32 of the path),
        # then bisection between the last free sample and the first touching one.
        samples = np.linspace(0.0, 1.0, 33)
        touching = [s for s in samples if gap(s) <= clearance]
        if not touching:
            continue
        if touching[0] == 0.0:
            raise ValueError(f"{finger} already touches '{object_geom}' at the start of a "
                             "segment: the object is placed too close to the hand")
        hi = touching[0]
        lo = hi - samples[1]
        for _ in range(14):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if gap(mid) > clearance else (lo, mid)
        out[idx] = start[idx] + lo * (target[idx] - start[idx])
    return out


class Demonstrator:
    """The human22 hand doing one grasp in front of a simulated Kinect."""

    def __init__(self, grasp: str = "cylindrical", distance: float = DEFAULT_DISTANCE,
                 speed: float = 1.0, loop: bool = True, drift: float = 0.0, seed: int = 0,
                 intrinsics: KinectIntrinsics | None = None,
                 noise: KinectDepthNoise | None = None, calibration_s: float = 0.0) -> None:
        if not 0.5 <= distance <= 3.0:
            raise ValueError(f"distance must be within 0.5-3.0 m (the Kinect sees from "
                             f"0.5 m), got {distance}")
        if not 0.0 <= drift <= 0.3:
            raise ValueError(f"drift must be within 0-0.3 m, got {drift}")
        if not 0.0 <= calibration_s <= 120.0:
            raise ValueError(f"calibration_s must be within 0-120 s, got {calibration_s}")
        self.hand = load_hand("human22")
        self.grasp: Grasp = grasp_by_name(grasp)
        self.intrinsics = intrinsics or KinectIntrinsics()
        self.distance, self.drift = float(distance), float(drift)
        names, limits = self.hand.joint_names, self.hand.joint_limits
        rest = posture(names, **(self.grasp.rest or REST))
        pre = posture(names, **self.grasp.preshape)
        closed = np.clip(posture(names, **self.grasp.closed), limits[:, 0], limits[:, 1])
        held = self.grasp.held
        if held is not None and np.isnan(held.pos).any():  # BETWEEN_THUMB_AND_INDEX
            held = self._between_thumb_and_index(held, closed)
        self.held = held
        self.model = build_scene(self.hand, held, distance, self.intrinsics.fovy_deg,
                                 self.intrinsics.width, self.intrinsics.height)
        self.data = mujoco.MjData(self.model)
        if held is not None:
            # Open hand -> rest -> preshape -> closed, each finger stopping on the object.
            fingers = self.grasp.contact_fingers
            open_hand = np.zeros_like(rest)
            rest = close_on_object(self.model, self.data, self.hand, held.name, open_hand,
                                   rest, fingers)
            pre = close_on_object(self.model, self.data, self.hand, held.name, rest, pre,
                                  fingers)
            closed = close_on_object(self.model, self.data, self.hand, held.name, pre, closed,
                                     fingers)
        self.closed_posture = closed
        self.trajectory = GraspTrajectory(names, limits, rest, pre, closed, speed, loop)
        # The calibration phase first (0: none), ending on the grasp's first posture.
        self.calibration_s = float(calibration_s)
        self.calibration = (CalibrationTrajectory(names, limits, self.trajectory(0.0)[0],
                                                  self.calibration_s)
                            if self.calibration_s > 0 else None)
        self._object = (mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, held.name)
                        if held is not None else -1)
        self._object_pos = self.model.geom_pos[self._object].copy() if held is not None else None
        self._forearm = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "forearm")
        self._forearm_pos0 = self.model.body_pos[self._forearm].copy()
        self._marker_sites = np.array([mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, n)
                                       for n in self.hand.marker_names])
        self.kinect = SimulatedKinect(self.model, "kinect", self.intrinsics, noise, seed,
                                      static_group=STATIC_GROUP)
        self.camera_id = self.kinect.renderer.camera_id

    def _between_thumb_and_index(self, held: HeldObject, closed: np.ndarray) -> HeldObject:
        """A sphere midway between the thumb and index pads of the closed posture, sized
        so both close on it (1.5 mm short of their closed target)."""
        model = build_scene(self.hand, None, self.distance, self.intrinsics.fovy_deg,
                            self.intrinsics.width, self.intrinsics.height)
        data = mujoco.MjData(model)
        flat = closed.copy()
        flat[[self.hand.joint_names.index(n)
              for n in ("forearm_roll", "wrist_yaw", "wrist_pitch")]] = 0.0
        data.qpos[self.hand.qpos_index] = flat  # wrist straight: palm frame = forearm frame
        mujoco.mj_kinematics(model, data)
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)
               for n in ("thumb_distal_geom", "index_distal_geom")]
        fromto = np.zeros(6)
        gap = mujoco.mj_geomDistance(model, data, ids[0], ids[1], 0.2, fromto)
        forearm = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "forearm")
        centre_world = 0.5 * (fromto[:3] + fromto[3:])
        centre = (centre_world - data.xpos[forearm]) @ data.xmat[forearm].reshape(3, 3)
        radius = float(np.clip(gap / 2 + 0.0015, 0.004, 0.015))
        return replace(held, pos=tuple(centre), size=(radius,))

    @property
    def marker_names(self) -> list[str]:
        return list(self.hand.marker_names)

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Pose the scene at time t: joints from the calibration phase (t below
        calibration_s), then from the grasp trajectory; the hand drifted."""
        calibrating = self.calibration is not None and t < self.calibration_s
        if calibrating:
            q, qd = self.calibration(t)
        else:
            q, qd = self.trajectory(t - self.calibration_s)
        if self._object >= 0:
            # The subject calibrates with the empty hand and picks the object up after: far
            # behind the camera's far plane meanwhile (the fingers' moves would cross it).
            self.model.geom_pos[self._object] = (self._object_pos + (0.0, 0.0, -100.0)
                                                 if calibrating else self._object_pos)
        self.data.qpos[self.hand.qpos_index] = q
        if self.drift > 0:
            # still during the calibration (its flat frames must not move), from 0 after it
            phase = 2 * np.pi * max(t - self.calibration_s, 0.0) / DRIFT_PERIOD
            offset = self.drift * np.array([np.sin(phase), 0.3 * np.sin(0.7 * phase),
                                            0.5 * np.sin(2 * phase)])
            self.model.body_pos[self._forearm] = self._forearm_pos0 + offset
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        return q, qd

    def markers_in_camera(self) -> np.ndarray:
        """The 22 marker points in the camera optical frame (x right, y down, z ahead), m."""
        pos, rot = camera_pose(self.model, self.data, self.camera_id)
        return (self.data.site_xpos[self._marker_sites] - pos) @ rot

    def frame(self, t: float) -> Frame:
        q, qd = self.pose(t)
        rgb, depth_mm, true_depth = self.kinect.capture(self.data)
        return Frame(t, q, qd, rgb, depth_mm, true_depth, self.markers_in_camera())

    def close(self) -> None:
        self.kinect.close()

    def __enter__(self) -> Demonstrator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

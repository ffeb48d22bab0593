"""Ground truth for the capture tests: MuJoCo forward kinematics of the human hand model.

The oracle is independent of the capture code: the joint angles we set, and the marker
sites of `hand_description`'s `human22` MJCF, worn on the back of the hand as on the
demonstrator (hand_sim.demonstrator_scene), as MuJoCo places them.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

import mujoco

from hand_description import load_hand
from hand_sim.demonstrator_scene import wear_markers_on_the_back
from hand_skill_capture.skeleton import MARKERS

HAND = load_hand("human22")
LOWER, UPPER = HAND.joint_limits.T
_SPEC = mujoco.MjSpec.from_file(str(HAND.mjcf_path))
wear_markers_on_the_back(_SPEC, HAND.marker_names)
_MODEL = _SPEC.compile()
_DATA = mujoco.MjData(_MODEL)
_SITES = [mujoco.mj_name2id(_MODEL, mujoco.mjtObj.mjOBJ_SITE, m) for m in MARKERS]
# a camera 0.75 m from the hand, looking at the palm from above and the side (seed 003:
# capture at 70-80 cm)
CAM_R = Rotation.from_euler("xyz", [150, 15, 25], degrees=True).as_matrix()
CAM_T = np.array([0.04, -0.03, 0.75])


def markers(q: np.ndarray) -> np.ndarray:
    """The 22 marker points (camera frame, m) at the 22 human joint angles q."""
    _DATA.qpos[HAND.qpos_index] = np.asarray(q, float)
    mujoco.mj_kinematics(_MODEL, _DATA)
    return _DATA.site_xpos[_SITES] @ CAM_R.T + CAM_T


def random_pose(rng: np.random.Generator, scale: float = 0.9, wrist: float = 0.4) -> np.ndarray:
    q = LOWER + (UPPER - LOWER) * rng.uniform(0, 1, len(LOWER)) * scale
    q = np.clip(q, LOWER, UPPER)
    q[19:] *= wrist
    return q


def calibration_frames(rng: np.random.Generator, n_flat: int = 8, n_motion: int = 30,
                       noise: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    flat = np.array([markers(np.zeros(22)) for _ in range(n_flat)])
    motion = np.array([markers(random_pose(rng)) for _ in range(n_motion)])
    return flat + rng.normal(0, noise, flat.shape), motion + rng.normal(0, noise, motion.shape)

"""Named scenes: what lies in front of the hand when the simulation starts."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import yaml

from hand_description import HandModel
from hand_sim.scene_objects import SEED_SPHERE_RADIUS, SceneObject, parse_objects

SCENES = ("empty", "sphere", "cylinder", "box")


def palm_frame(hand: HandModel) -> tuple[np.ndarray, np.ndarray]:
    """World position of the palm centre and the palm normal, in the hand's scene."""
    path = hand.scene_path or hand.mjcf_path
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "palm_center")
    if site < 0:
        raise ValueError("this hand has no 'palm_center' site: give scene objects as a YAML "
                         "file with explicit positions")
    return data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3)[:, 2].copy()


def scene_objects(scene: str, hand: HandModel) -> list[SceneObject]:
    """Objects for a scene name (SCENES) or a YAML file `objects: [{name, shape, ...}]`."""
    if scene in ("", "empty"):
        return []
    if scene not in SCENES:
        return _from_file(Path(scene))
    centre, normal = palm_frame(hand)
    if scene == "sphere":
        # seed 004_e10886e0809e0078: sphere of radius 2.75 cm; 50 g chosen (a light ball).
        r = SEED_SPHERE_RADIUS
        return [SceneObject("sphere", "sphere", (r,), tuple(centre + normal * (r + 0.002)),
                            0.05)]
    if scene == "cylinder":
        # chosen: a 2.5 cm-radius, 12 cm can of 100 g lying across the palm (seed 003's
        # cylindrical grasp).
        quat = (0.7071068, 0.7071068, 0.0, 0.0)  # axis along y, across the fingers
        return [SceneObject("cylinder", "cylinder", (0.025, 0.06),
                            tuple(centre + normal * 0.027), 0.1, quat=quat)]
    # chosen: a 5 x 5 x 5 cm box of 80 g (lateral / from-the-top grasps of seed 003).
    return [SceneObject("box", "box", (0.025, 0.025, 0.025), tuple(centre + normal * 0.027),
                        0.08)]


def _from_file(path: Path) -> list[SceneObject]:
    if not path.is_file():
        raise ValueError(f"scene '{path}' is neither one of {', '.join(SCENES)} nor a file")
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"scene file {path}: not valid YAML ({exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("objects"), list):
        raise ValueError(f"scene file {path}: expected 'objects: [...]' at the top")
    try:
        return parse_objects(doc["objects"])
    except ValueError as exc:
        raise ValueError(f"scene file {path}: {exc}") from None

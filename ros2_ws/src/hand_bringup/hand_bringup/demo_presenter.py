"""Where the demo's presenter holds the sphere: where the demonstrated grasp closes.

A grasping benchmark presents the object where the hand will close on it. For the
sphere grasps (precision, prehensile) the robot's fingertips, in the demonstrator's
closed posture mapped through the capture's own retargeting (hand_skill_capture's
config/retarget_pupin.yaml), meet 50-75 mm above the palm, not on it: a sphere lying on
the palm centre (hand_sim's "sphere" scene) is touched by the thumb alone. So the demo
presents seed 004's 2.75 cm sphere at the centre that best fits those fingertips at one
sphere radius (least squares), and writes it as a hand_sim scene file. Only the
presenter's placement uses the demonstrator's closed posture; the capture still sees only
the camera images.
Other scenes (the cylinder across the palm, the box) keep hand_sim's poses.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hand_sim.scene_objects import SEED_SPHERE_RADIUS

SPHERE_MASS = 0.05  # kg, as hand_sim's "sphere" scene


def retargeted_closed_posture(grasp: str, robot: Any) -> np.ndarray:
    """The robot's joint angles for the demonstrator's closed posture of `grasp`, through
    the capture node's default retargeting."""
    from hand_sim.demonstrator import Demonstrator
    from hand_skill_capture.retarget import HUMAN_JOINTS, Retargeter

    with Demonstrator(grasp, loop=False) as demo:
        closed, names = demo.closed_posture, list(demo.hand.joint_names)
    human = closed[[names.index(n) for n in HUMAN_JOINTS]]
    return Retargeter.from_yaml(robot=robot)(human).positions


def fingertip_sphere_centre(robot: Any, q: np.ndarray,
                            radius: float = SEED_SPHERE_RADIUS) -> tuple[np.ndarray, float]:
    """World centre of the sphere of `radius` that best fits the fingertip sites with the
    robot at joint angles q, and the RMS misfit, m."""
    import mujoco
    from scipy.optimize import least_squares

    from hand_sim.simulation import HandSimulation

    sim = HandSimulation(robot)
    sim.data.qpos[sim.joint_qpos] = q
    mujoco.mj_kinematics(sim.model, sim.data)
    tips = sim.data.site_xpos[sim.tip_sites].copy()
    fit = least_squares(lambda c: np.linalg.norm(tips - c, axis=1) - radius, tips.mean(axis=0))
    return fit.x, float(np.sqrt(np.mean(fit.fun ** 2)))


def write_presented_sphere(grasp: str, robot: Any, path: Path) -> tuple[Path, np.ndarray, float]:
    """A hand_sim scene file with the sphere where `grasp` closes; (path, centre, misfit)."""
    centre, misfit = fingertip_sphere_centre(robot, retargeted_closed_posture(grasp, robot))
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {"objects": [{"name": "sphere", "shape": "sphere", "size": [SEED_SPHERE_RADIUS],
                        "pos": [round(float(v), 6) for v in centre], "mass": SPHERE_MASS}]}
    path.write_text(f"# make demo: the sphere where the demonstrated '{grasp}' grasp closes "
                    "(hand_bringup.demo_presenter)\n" + yaml.safe_dump(doc))
    return path, centre, misfit

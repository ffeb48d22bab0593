"""The robot hand at a recorded instant, in MuJoCo: contacts and one rendered picture.

The simulator's scene is rebuilt (hand_sim's HandSimulation with the same scene objects),
its joints set to the recorded /hand/joint_states and the object to its recorded /tf pose;
MuJoCo's collision detection then says which hand bodies touch the object, and an
offscreen render (MuJoCo's Renderer on EGL, as the demonstrator's camera renders, no
display or GPU needed) shows it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from hand_bringup.demo_analysis import HoldState


class RecordedScene:
    """The simulator's model posed at a recorded state."""

    def __init__(self, hand: Any, scene: str, state: HoldState) -> None:
        import mujoco

        from hand_sim.scenes import scene_objects
        from hand_sim.simulation import HandSimulation

        self.sim = HandSimulation(hand, scene_objects(scene, hand))
        m, d = self.sim.model, self.sim.data
        index = {n: i for i, n in enumerate(hand.joint_names)}
        for name, q in zip(state.joint_names, state.joint_positions):
            if name in index:
                d.qpos[self.sim.joint_qpos[index[name]]] = q
        self.object = self.sim.object_names[0] if self.sim.object_names else None
        if self.object and state.object_position is not None:
            joint = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{self.object}_free")
            adr = m.jnt_qposadr[joint]
            x, y, z, w = state.object_quat_xyzw
            d.qpos[adr:adr + 7] = [*state.object_position, w, x, y, z]  # MuJoCo: w first
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)

    def contacts(self) -> dict[str, float]:
        """Hand body -> contact force, N, on the scene object in this state."""
        return self.sim.object_contact_forces(self.object) if self.object else {}

    def touching_fingertips(self) -> list[str]:
        """Fingers whose fingertip link touches the object in this state."""
        if not self.object:
            return []
        forces = self.sim.tip_object_forces(self.object)
        return [f for f, v in zip(self.sim.hand.finger_names, forces) if v > 0.0]

    def render(self, path: Path, width: int = 800, height: int = 600) -> Path:
        """A PNG of the hand (and the object, where it is held), looking at the palm."""
        os.environ.setdefault("MUJOCO_GL", "egl")
        import mujoco
        from PIL import Image

        m, d = self.sim.model, self.sim.data
        m.vis.global_.offwidth = max(m.vis.global_.offwidth, width)
        m.vis.global_.offheight = max(m.vis.global_.offheight, height)
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        # the palm, not the object: an object that was dropped would leave the hand out
        camera.lookat[:] = self.sim.site_position("palm_center")
        camera.distance, camera.azimuth, camera.elevation = 0.32, 150.0, -35.0
        with mujoco.Renderer(m, height, width) as renderer:
            renderer.update_scene(d, camera)
            pixels = renderer.render()
        path.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(np.ascontiguousarray(pixels)).save(path)
        return path

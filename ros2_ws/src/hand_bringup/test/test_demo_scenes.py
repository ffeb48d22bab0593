"""The demo presents an object for each grasp it names, by the demonstrator's own names."""

from __future__ import annotations

from hand_bringup.demo_scenes import GRASP_SCENES, scene_for
from hand_sim.grasp_trajectories import GRASPS
from hand_sim.scenes import SCENES


def test_every_listed_grasp_is_a_demonstrator_grasp_on_a_known_scene():
    """A key the demonstrator does not call a grasp (an alias) would never be looked up:
    `--grasp power` once ran on the empty scene because the sphere was listed as 'prehensile'."""
    assert set(GRASP_SCENES) <= set(GRASPS), set(GRASP_SCENES) - set(GRASPS)
    assert set(GRASP_SCENES.values()) <= set(SCENES)
    assert scene_for("power") == scene_for("precision") == "sphere"

"""Which object the demo presents to the robot for each demonstrated grasp.

A module of its own because both the demo's runner (`demo`, which starts the simulator
on that scene) and its report (`demo_report`, which names and analyses the scene of each
bag) need it, and the report must not import the runner.
"""

from __future__ import annotations

# The object presented to the robot for each demonstrated grasp (hand_sim scenes);
# a grasp the demonstrator gains later runs on the empty scene until it is listed here.
GRASP_SCENES = {"cylindrical": "cylinder", "top": "box", "lateral": "box",
                "power": "sphere", "precision": "sphere", "pinch": "empty",
                "open_close": "empty"}


def scene_for(grasp: str) -> str:
    """The hand_sim scene of the robot for a demonstrated grasp."""
    return GRASP_SCENES.get(grasp, "empty")

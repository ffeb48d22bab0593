"""Named grasps as joint targets plus feed-forward squeeze (a JointTrajectoryPoint's
positions and effort): the target lies inside the object, the effort is the grip."""

from __future__ import annotations

import numpy as np

from hand_description import HandModel

# Power grasp of the 2.75 cm-radius sphere of seed 004_e10886e0809e0078 lying in the palm
# (hand_sim scene "sphere"). Chosen by a search on the pupin preset: every fingertip
# reaches the sphere, the fingers cage it against the opposed thumb. The fingers' grip is
# their targets inside the sphere alone; a feed-forward squeeze on them pushes it out
# toward the wrist (since the pip and dip flexors flex the mcp over its whole range, they
# add to it: 0.06 N m per joint let the sphere move 6.4 mm, 0.02 N m 4.6 mm, none 2.9 mm),
# the thumb presses with 0.14 N m per flexion joint (over DDS 0.10 left it at ~0.5 N).
SPHERE_FINGERS = (1.2, 1.2, 0.8)   # mcp, pip, dip target, rad
SPHERE_THUMB = (0.9, 0.5, 0.6, 0.5)  # abd, mcp, pip, dip target, rad
SPHERE_SQUEEZE = 0.0               # N m on every flexion joint of index..little
SPHERE_THUMB_SQUEEZE = 0.14        # N m on the thumb's flexion joints
# s to reach the targets: closing fast cages the sphere before the first finger to touch
# pushes it (closing in 1.2 s let it move 6 mm after contact, in 0.5 s 2 mm)
SPHERE_CLOSE_TIME = 0.5


def sphere_power_grasp(hand: HandModel) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(joint names, target positions rad, feed-forward efforts N m) for the fingers."""
    names, pos, eff = [], [], []
    for finger in hand.finger_names:
        values = SPHERE_THUMB if finger == "thumb" else (0.0, *SPHERE_FINGERS)
        for joint, value in zip(("abd", "mcp", "pip", "dip"), values):
            name = f"{finger}_{joint}"
            if name in hand.joint_names:
                names.append(name)
                pos.append(value)
                eff.append(0.0 if joint == "abd" else SPHERE_THUMB_SQUEEZE
                           if finger == "thumb" else SPHERE_SQUEEZE)
    return names, np.array(pos), np.array(eff)

"""A scripted power grasp: servo targets that curl every finger around an object in the palm."""

import numpy as np

from hand_description import HandModel

# Chosen by trial on the pupin preset and the 2.75 cm sphere of seed 004: flexion
# joints curled to 1.2 rad, thumb abducted 0.8 rad, 15 N per tendon (a sixth of the
# 89 N rating); all five fingertips then touch the sphere.
CURL, THUMB_ABD, TENSION = 1.2, 0.8, 15.0


def closing_targets(hand: HandModel) -> np.ndarray:
    """Drum angles for all servos (wrist servos at 0) that close the hand."""
    q = np.zeros(hand.n_joints)
    for i, name in enumerate(hand.joint_names):
        if name.endswith(("_mcp", "_pip", "_dip")):
            q[i] = CURL
        elif name == "thumb_abd":
            q[i] = THUMB_ABD
    targets = np.zeros(len(hand.servo_names))
    theta = hand.drum_angle_for_tension(np.full(hand.n_tendons, TENSION), q)
    targets[:hand.n_tendons] = theta
    return targets

"""A scripted power grasp: servo targets that close the hand around the sphere in the palm.

One set of drum-angle targets, sent once; the servos slew there at their 5 rad/s. Each
tendon's target is the drum angle that gives its tension at the grasp posture
(``HandModel.drum_angle_for_tension``); where the sphere stops a finger short of that
posture the spring stretches further and the tension rises.

Chosen by trial on the pupin preset and the 2.75 cm sphere of seed 004 (scene "sphere",
gravity on, elliptic friction cones, skin friction 1.0): the fingers curl to
mcp/pip/dip = 1.2/1.2/0.8 rad at 8 N per tendon, their side-swing tendons are held
just taut (0.5 N: pulling them harder splays the fingers and rolls the sphere sideways),
and the thumb opposes at abd/mcp/pip/dip = 0.9/0.5/0.6/0.5 rad with 20 N per tendon,
so that it stops the sphere being squeezed back toward the wrist. Three or more fingertips
then press on the sphere and it moves < 5 mm relative to the palm after the first
fingertip contact (``test_grasp.py``). With every tension halved, or skin friction 0.1,
the grasp does not hold. (10 N per finger tendon held with half of it too once the pip and
dip flexors were routed to flex the mcp over its whole range instead of extending it past
~0.95 rad: they add to the mcp torque, and 8 N leaves the grasp the margin it had.)
Measured: thumb, ring and little press (5.7, 2.0, 3.5 N) and the sphere moves 2.0 mm; at
half tension the thumb loses it.
"""

from __future__ import annotations

import numpy as np

from hand_description import HandModel

FINGER_POSTURE = {"mcp": 1.2, "pip": 1.2, "dip": 0.8}  # rad, index..little
THUMB_POSTURE = {"abd": 0.9, "mcp": 0.5, "pip": 0.6, "dip": 0.5}  # rad
FINGER_TENSION = 8.0  # N per flexion tendon (a ninth of the 89 N rating was 10 N: see above)
THUMB_TENSION = 20.0  # N per thumb tendon
SPREAD_TENSION = 0.5  # N on the side-swing tendons of index..little: just taut


def grasp_posture(hand: HandModel) -> np.ndarray:
    """Joint angles (the fixed joint order) the grasp aims for; wrist and forearm at 0."""
    q = np.zeros(hand.n_joints)
    for i, name in enumerate(hand.joint_names):
        finger, _, key = name.partition("_")
        table = THUMB_POSTURE if finger == "thumb" else FINGER_POSTURE
        q[i] = table.get(key, 0.0) if finger in hand.finger_names else 0.0
    return q


def grasp_tensions(hand: HandModel, force_scale: float = 1.0) -> np.ndarray:
    """Tension per tendon, N, the grasp sets up at its posture (times force_scale)."""
    out = []
    for name in hand.tendon_names:
        if name.startswith("thumb_"):
            out.append(THUMB_TENSION)
        elif name.endswith("_abd_tendon"):
            out.append(SPREAD_TENSION)
        else:
            out.append(FINGER_TENSION)
    return force_scale * np.asarray(out)


def closing_targets(hand: HandModel, force_scale: float = 1.0) -> np.ndarray:
    """Drum angles for all servos (wrist servos at 0) that close the hand."""
    targets = np.zeros(len(hand.servo_names))
    targets[:hand.n_tendons] = hand.drum_angle_for_tension(
        grasp_tensions(hand, force_scale), grasp_posture(hand))
    return targets

"""The named grasps against hand_description: limits, geometry of the fingertips, tendons."""

import mujoco
import numpy as np
import pytest
from scipy.optimize import least_squares, lsq_linear

from hand_bringup.grasp_library import (
    GRASPS, GraspError, get_grasp, grasp_names, grasp_setpoint, max_grip,
)
from hand_description import load_hand

SPHERE_RADIUS = 0.0275  # m, seed 004


@pytest.fixture(scope="module")
def hand():
    return load_hand("pupin")


def test_the_seven_grasps_exist():
    assert grasp_names() == ["open", "power", "precision", "pinch", "cylindrical", "top",
                             "lateral"]


@pytest.mark.parametrize("name", list(GRASPS))
def test_every_raw_angle_is_inside_the_joint_limits(hand, name):
    # the table itself, not the clamped setpoint: a clamp would hide a wrong table
    grasp = get_grasp(name)
    lower, upper = hand.joint_limits.T
    for finger, kinds in grasp.posture.items():
        for kind, angle in kinds.items():
            joint = f"{finger}_{kind}"
            assert joint in hand.joint_names, f"{name}: no joint {joint}"
            i = hand.joint_names.index(joint)
            assert lower[i] <= angle <= upper[i], f"{name}: {joint}={angle} outside limits"
    setpoint = grasp_setpoint(hand, name)
    assert setpoint.joint_names == hand.joint_names
    assert setpoint.positions.shape == (23,) and setpoint.efforts is None
    assert np.all(setpoint.positions >= lower) and np.all(setpoint.positions <= upper)


def test_grasps_differ_and_open_is_zero(hand):
    q = {n: grasp_setpoint(hand, n).positions for n in GRASPS}
    assert not q["open"].any()
    names = list(q)
    for a in range(len(names)):
        for b in range(a + 1, len(names)):
            assert np.abs(q[names[a]] - q[names[b]]).max() > 0.1, (names[a], names[b])


def _tips(hand, name):
    return hand.tip_positions(grasp_setpoint(hand, name).positions)


def test_pinch_brings_thumb_and_index_tips_together(hand):
    tips = _tips(hand, "pinch")
    thumb, index = hand.finger_names.index("thumb"), hand.finger_names.index("index")
    assert np.linalg.norm(tips[thumb] - tips[index]) < 0.005
    open_tips = _tips(hand, "open")
    assert np.linalg.norm(open_tips[thumb] - open_tips[index]) > 0.05


def test_precision_puts_every_fingertip_pad_on_the_sphere(hand):
    # Oracle: the distal capsule radius read from the compiled model, and an independent
    # sphere-centre fit. Tip sites sit on the capsule axis, so a pad touching the 2.75 cm
    # sphere puts its site at sphere radius + capsule radius from the centre.
    model = hand.make_model()
    pad = model.geom_size[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM,
                                            "index_distal_geom")][0]
    tips = _tips(hand, "precision")
    fit = least_squares(lambda c: np.linalg.norm(tips - c, axis=1) - (SPHERE_RADIUS + pad),
                        tips.mean(axis=0))
    distances = np.linalg.norm(tips - fit.x, axis=1)
    assert np.all(np.abs(distances - (SPHERE_RADIUS + pad)) < 0.003), distances
    # and the sphere sits on the palm side of the hand, not inside it
    assert (fit.x - hand.palm_center) @ hand.palm_normal > SPHERE_RADIUS


def test_closing_grasps_bring_the_fingertips_to_the_palm_side(hand):
    lift = lambda name: (_tips(hand, name) - hand.palm_center) @ hand.palm_normal  # noqa: E731
    for name in ("power", "precision", "cylindrical", "top", "lateral"):
        assert np.all(lift(name) > lift("open") + 0.02), name


@pytest.mark.parametrize("name", [n for n in GRASPS if n != "open"])
def test_grip_efforts_are_reachable_by_tendons_within_their_limit(hand, name):
    grip = 0.9 * max_grip(hand, name)
    setpoint = grasp_setpoint(hand, name, grip)
    assert np.isclose(np.abs(setpoint.efforts).max(), grip)
    # Oracle: a bounded least-squares solve (scipy) for tensions 0 <= f <= f_max that
    # give exactly these joint torques through the routing matrix.
    P = hand.P(setpoint.positions)
    solved = lsq_linear(P, setpoint.efforts, bounds=(0.0, hand.rated_tension),
                        method="bvls")
    assert np.abs(P @ solved.x - setpoint.efforts).max() < 1e-6 * grip
    wrist = [hand.joint_names.index(j) for j in ("forearm_roll", "wrist_yaw", "wrist_pitch")]
    assert np.abs(setpoint.efforts[wrist]).max() < 1e-9  # no tendon reaches the wrist


def test_grip_past_the_tendon_limit_is_refused(hand):
    limit = max_grip(hand, "power")
    assert 0.1 < limit < 2.0
    with pytest.raises(GraspError, match="tendon limit"):
        grasp_setpoint(hand, "power", limit * 1.01)
    # Oracle: at 1.01 x the limit no tensions within [0, f_max] give the torques
    over = grasp_setpoint(hand, "power", limit).efforts * 1.01
    P = hand.P(grasp_setpoint(hand, "power").positions)
    solved = lsq_linear(P, over, bounds=(0.0, hand.rated_tension), method="bvls")
    assert np.abs(P @ solved.x - over).max() > 1e-4


@pytest.mark.parametrize("grip", [-0.1, float("nan"), float("inf")])
def test_bad_grip_is_a_clear_error(hand, grip):
    with pytest.raises(GraspError, match="grip must be"):
        grasp_setpoint(hand, "power", grip)


def test_open_takes_no_grip_and_unknown_names_are_refused(hand):
    assert not grasp_setpoint(hand, "open", 0.0).efforts.any()
    with pytest.raises(GraspError, match="squeezes nothing"):
        grasp_setpoint(hand, "open", 0.1)
    with pytest.raises(GraspError, match="choose one of: open, power"):
        grasp_setpoint(hand, "fist")


def test_other_presets_get_setpoints_inside_their_own_limits():
    hand = load_hand("human22")
    for name in GRASPS:
        q = grasp_setpoint(hand, name).positions
        assert np.all(q >= hand.joint_limits[:, 0]) and np.all(q <= hand.joint_limits[:, 1])

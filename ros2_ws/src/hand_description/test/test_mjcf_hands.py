"""HandModel on tendon hands that are none of ours (the MJCF fixtures in mjcf_hands/, also
used by hand_sim's and hand_control's tests): a two-finger gripper with tendon motors and a
passive extensor, and a three-finger hand with drums of two sizes and series springs."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from hand_description import HandModel, load_hand

HANDS = Path(__file__).with_name("mjcf_hands")


@pytest.fixture(scope="module")
def gripper2():
    return HandModel.from_mjcf(HANDS / "gripper2.xml")


@pytest.fixture(scope="module")
def hand3():
    return HandModel.from_mjcf(HANDS / "hand3.xml")


def test_names_come_from_the_model(gripper2, hand3):
    assert gripper2.finger_names == ["left", "right"]
    assert gripper2.joint_names == ["wrist", "left_mcp", "left_pip", "right_mcp", "right_pip"]
    assert gripper2.tendon_names == ["left_flexor", "left_extensor", "right_flexor",
                                     "right_extensor"]
    assert gripper2.servo_names == ["left_flexor_motor", "wrist_servo", "right_flexor_motor"]
    assert hand3.finger_names == ["thumb", "index", "middle"]
    assert "thumb_drum" not in hand3.joint_names and hand3.n_joints == 7  # drums excluded
    assert hand3.drum_joint_names == ["thumb_drum", "index_drum", "middle_drum"]


def test_capstan_friction_only_where_the_model_asks(gripper2, hand3):
    """Seed 003's mu = 0.14 is the Pupin hand's (its preset writes it into the MJCF); a
    model that gives none has none, one that gives its own has its own."""
    assert gripper2.pulley_friction == 0.0
    assert hand3.pulley_friction == pytest.approx(0.1)
    assert load_hand("pupin").pulley_friction == pytest.approx(0.14)


def test_drums_of_two_sizes(hand3):
    """The drum radius is each servo's 1/gear; with drums of two sizes the hand has no one
    drum radius (0), and its rating is the least the drum servos' torque limit gives:
    0.3 N m over the 5 mm drum = 60 N (the 4 mm thumb drum would give 75 N)."""
    np.testing.assert_allclose(hand3.tendon_drum_radius, [0.004, 0.005, 0.005])
    assert hand3.drum_radius == 0.0
    assert hand3.rated_tension == pytest.approx(0.3 / 0.005)


def test_drum_angle_gives_the_tension_in_mujoco(hand3):
    """theta = (f / k + delta_h(q)) / r_w per tendon, each at its own drum: MuJoCo's series
    spring then pulls f (the model's own spring, not HandModel's formula)."""
    q = np.clip(np.full(hand3.n_joints, 0.5), *hand3.joint_limits.T)
    f = np.array([4.0, 7.0, 11.0])
    theta = hand3.drum_angle_for_tension(f, q)
    model = hand3.make_model()
    data = mujoco.MjData(model)
    data.qpos[hand3.qpos_index] = q
    data.qpos[hand3.drum_qpos_index] = hand3.tendon_drum_radius * theta
    mujoco.mj_forward(model, data)
    stretch = data.ten_length - model.tendon_lengthspring[:, 1]
    np.testing.assert_allclose(model.tendon_stiffness * stretch, f, rtol=1e-6)
    # a subset of the tendons: the same angles
    np.testing.assert_allclose(hand3.drum_angle_for_tension(f[[2, 0]], q, [2, 0]),
                               theta[[2, 0]], rtol=1e-12)


def test_no_drum_angle_for_a_tendon_without_a_drum(gripper2):
    """drum radius 0 (a tendon motor, or no actuator): a clear error, not a division by 0."""
    with pytest.raises(ValueError, match="left_flexor, left_extensor, right_flexor, "
                                         "right_extensor are not wound on a servo drum"):
        gripper2.drum_angle_for_tension(np.ones(4), np.zeros(5))

"""The teleop core without a terminal or middleware: keys to actions, limits, estop."""

import numpy as np
import pytest

from hand_bringup.grasp_library import grasp_setpoint
from hand_bringup.teleop_state import GRASP_KEYS, KEY_HELP, Teleop
from hand_description import load_hand


@pytest.fixture(scope="module")
def hand():
    return load_hand("pupin")


def test_no_key_sequence_commands_past_a_limit(hand):
    rng = np.random.default_rng(3)
    t = Teleop(hand, step=0.5)
    t.seed({})
    keys = ["RIGHT", "LEFT", "UP", "DOWN", "TAB", "BTAB", "]", "[", "c", "o", *GRASP_KEYS,
            "1", "6", "l", "h"]
    lower, upper = hand.joint_limits.T
    for key in rng.choice(keys, 3000):
        action = t.key(str(key))
        assert np.all(t.targets >= lower) and np.all(t.targets <= upper), key
        assert action.kind in ("send", "none")


def test_jog_moves_only_the_selected_joint_by_the_step(hand):
    t = Teleop(hand, step=0.05)
    t.seed({n: 0.1 for n in hand.joint_names})
    t.key("3"), t.key("DOWN"), t.key("DOWN")  # middle_pip
    before = t.targets.copy()
    action = t.key("RIGHT")
    assert action.kind == "send" and action.duration == pytest.approx(0.3)
    changed = np.flatnonzero(t.targets != before)
    assert [hand.joint_names[i] for i in changed] == ["middle_pip"]
    assert t.targets[changed[0]] == pytest.approx(0.15)


def test_grasp_keys_set_the_library_posture_and_grip(hand):
    t = Teleop(hand, grip=0.05)
    action = t.key("R")
    assert action.kind == "send" and action.duration == pytest.approx(2.0)
    expected = grasp_setpoint(hand, "precision", 0.05)
    assert np.array_equal(t.targets, expected.positions)
    assert np.allclose(action.efforts, expected.efforts)
    assert t.key("O").efforts is None  # open carries no squeeze


def test_jog_and_open_close_wait_for_the_measured_angles(hand):
    t = Teleop(hand)
    assert t.key("RIGHT").kind == "none" and "no joint_states yet" in t.status
    assert t.key("c").kind == "none"
    assert t.key("P").kind == "send"  # a grasp is absolute: it needs no seed
    t.seed({"thumb_abd": 0.2})
    assert t.key("RIGHT").kind == "send"


def test_estop_blocks_sending_until_released(hand):
    t = Teleop(hand)
    t.seed({})
    assert t.key("e").estop is True
    assert t.key("RIGHT").kind == "none" and "estop is on" in t.status
    assert t.key(" ").estop is False
    assert t.key("RIGHT").kind == "send"


def test_seed_takes_only_the_first_measurement_and_ignores_nan(hand):
    t = Teleop(hand)
    t.seed({"index_mcp": 0.7, "index_pip": float("nan"), "wrist_yaw": 9.0})
    t.seed({"index_mcp": 0.1})
    i = hand.joint_names.index
    assert t.targets[i("index_mcp")] == 0.7 and t.targets[i("index_pip")] == 0.0
    assert t.targets[i("wrist_yaw")] == hand.joint_limits[i("wrist_yaw"), 1]  # clamped


def test_wrist_cannot_be_opened_or_closed_and_screen_lists_every_key(hand):
    t = Teleop(hand)
    t.key("6")
    assert t.group_name == "wrist" and t.key("c").kind == "none"
    screen = "\n".join(t.screen(None, None))
    for keys, what in KEY_HELP:
        assert keys in screen and what in screen
    assert "no joint_states" in screen and t.key("q").kind == "quit"


@pytest.mark.parametrize("key", ["²", "٣", "é", "RESIZE", "KEY_F(1)", "0", "9", ""])
def test_odd_keys_do_nothing(hand, key):
    t = Teleop(hand)
    before = (t.group, t.joint, t.targets.copy())
    assert t.key(key).kind == "none"
    assert (t.group, t.joint) == before[:2] and np.array_equal(t.targets, before[2])


def test_header_says_how_many_hear_the_setpoints(hand):
    """The header counts the setpoints' subscribers (1 subscriber, 0/2 subscribers), and
    says nothing when it is not told."""
    t = Teleop(hand)
    assert t.screen(None, None, "/hand", 1)[0].endswith("joint_targets: 1 subscriber")
    assert t.screen(None, None, "/hand", 0)[0].endswith("joint_targets: 0 subscribers")
    assert "joint_targets" not in t.screen(None, None, "/hand")[0]

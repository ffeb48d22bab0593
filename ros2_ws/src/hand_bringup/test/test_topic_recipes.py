"""The README's topic recipes: every line parses, and the grasp lines carry the library's grasps."""

import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from hand_bringup.grasp_library import GRASPS, grasp_setpoint
from hand_description import load_hand
from hand_runtime import message_yaml

README = Path(__file__).resolve().parents[4] / "README.md"


def recipe_block() -> str:
    if not README.exists():
        pytest.skip("README.md is not beside the workspace (installed package)")
    text = README.read_text()
    section = text[text.index("### Topic recipes"):]
    return re.search(r"```bash\n(.*?)```", section, re.S).group(1)


def recipe_lines() -> list[tuple[str, list[str]]]:
    """(comment above, argv) of every `topic pub` line, with $J and $T expanded."""
    block = recipe_block()
    env = dict(re.findall(r'^(\w+)="?(.*?)"?$', block, re.M)[:2])
    out, comment = [], ""
    for line in block.splitlines():
        if line.startswith("#"):
            comment = line
        elif " topic pub " in line:
            for name, value in env.items():
                line = line.replace(f"${name}", value)
            out.append((comment, shlex.split(line)))
    return out


def test_every_pub_line_parses_and_each_has_a_hand_and_a_ros2_twin():
    lines = recipe_lines()
    assert len(lines) >= 2 * (len(GRASPS) + 5)
    for comment, argv in lines:
        assert argv[:3] in (["hand", "topic", "pub"], ["ros2", "topic", "pub"]), argv
        assert "--once" in argv
        positional = [a for a in argv[3:] if not a.startswith("-") and a not in
                      ("1", "3", "reliable", "transient_local")]
        topic, type_name, values = positional
        message_yaml.from_yaml(type_name, values)  # raises on a bad recipe
        if topic == "/hand/estop":
            assert argv[argv.index("--qos-durability") + 1] == "transient_local"
    hand_lines = [a[3:] for _, a in lines if a[0] == "hand"]
    ros2_lines = [a[3:] for _, a in lines if a[0] == "ros2"]
    # ros2's extras: wait for a subscriber, keep the writer 3 s (ros2 keeps it 0.1 s after
    # --once, too short for a reliable delivery to a reader on another DDS vendor)
    strip = lambda a: [x for x in a if x not in ("-w", "1", "--keep-alive", "3",  # noqa: E731
                                                 "--qos-reliability", "reliable")]
    assert [strip(a) for a in hand_lines] == [strip(a) for a in ros2_lines]


@pytest.mark.parametrize("name", list(GRASPS))
def test_grasp_recipes_send_the_library_grasp(name):
    hand = load_hand("pupin")
    found = [argv for comment, argv in recipe_lines()
             if comment.startswith(f"# grasp {name}:") and argv[0] == "hand"]
    assert len(found) == 1, name
    msg = message_yaml.from_yaml("trajectory_msgs/msg/JointTrajectory", found[0][-1])
    assert list(msg.joint_names) == hand.joint_names
    expected = grasp_setpoint(hand, name).positions
    assert np.allclose(msg.points[0].positions, expected, atol=1e-3)

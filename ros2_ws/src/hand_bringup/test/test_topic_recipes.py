"""docs/teleoperation.md's topic recipes: every `topic pub` line parses into the message it
names, each `hand` line has its `ros2` twin, and the estop lines are transient local.
(tests/test_docs.py checks the grasp table's values against the grasp library; the
teleop tests run these lines against a live sim.)"""

import re
import shlex
from pathlib import Path

import pytest

from hand_runtime import message_yaml

DOC = Path(__file__).resolve().parents[4] / "docs" / "teleoperation.md"


def doc_blocks() -> list[str]:
    """The doc's ```bash blocks."""
    if not DOC.exists():
        pytest.skip("docs/teleoperation.md is not beside the workspace (installed package)")
    return re.findall(r"```bash\n(.*?)```", DOC.read_text(), re.S)


def recipe_block() -> str:
    """The block that sets J, T and P (power's posture) and publishes them."""
    (block,) = [b for b in doc_blocks() if re.search(r'^J="', b, re.M)]
    return block


def shell_variables(block: str) -> dict[str, str]:
    return dict(re.findall(r'^(\w+)="?(.*?)"?(?:\s+#.*)?$', block, re.M))


def pub_lines() -> list[list[str]]:
    """argv of every `topic pub` line of the doc, its shell variables expanded."""
    blocks = doc_blocks()
    env = {k: v for b in blocks for k, v in shell_variables(b).items()}
    out = []
    for line in "\n".join(blocks).splitlines():
        if " topic pub " in line:
            for name in sorted(env, key=len, reverse=True):
                line = line.replace(f"${name}", env[name])
            out.append(shlex.split(line))
    return out


def test_every_pub_line_parses_and_each_has_a_hand_and_a_ros2_twin():
    """Each doc line publishes a well-formed message, and says the same as its ros2 twin."""
    lines = pub_lines()
    assert len(lines) >= 5, lines  # grasp, grip, estop: hand's and ros2's
    for argv in lines:
        assert argv[:3] in (["hand", "topic", "pub"], ["ros2", "topic", "pub"]), argv
        assert "--once" in argv
        positional = [a for a in argv[3:] if not a.startswith("-") and a not in
                      ("1", "3", "reliable", "transient_local")]
        topic, type_name, values = positional
        message_yaml.from_yaml(type_name, values)  # raises on a bad recipe
        if topic == "/hand/estop":
            assert argv[argv.index("--qos-durability") + 1] == "transient_local"
    # ros2's extras: wait for a subscriber, keep the writer 3 s (ros2 keeps it 0.1 s after
    # --once, too short for a reliable delivery to a reader on another DDS vendor)
    strip = lambda a: [x for x in a if x not in ("-w", "1", "--keep-alive", "3",  # noqa: E731
                                                 "--qos-reliability", "reliable")]
    hand_lines = [strip(a[3:]) for a in lines if a[0] == "hand"]
    ros2_lines = [strip(a[3:]) for a in lines if a[0] == "ros2"]
    assert all(r in hand_lines for r in ros2_lines), "a ros2 line with no hand twin"
    assert len(ros2_lines) >= 2


def test_the_recipe_sets_power_and_names_every_joint():
    """The recipe's J and P are the hand's joint order and the library's power posture."""
    from hand_bringup.grasp_library import grasp_setpoint
    from hand_description import load_hand

    hand = load_hand("pupin")
    env = shell_variables(recipe_block())
    msg = message_yaml.from_yaml(env["T"], f"{{joint_names: {env['J']}, points: "
                                 f"[{{positions: {env['P']}}}]}}")
    assert list(msg.joint_names) == hand.joint_names
    assert list(msg.points[0].positions) == pytest.approx(
        grasp_setpoint(hand, "power").positions, abs=1e-3)

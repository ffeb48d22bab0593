"""`hand launch`: real child processes, real signals, output prefixes and exit codes."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from hand_bringup.launch_file import parse_launch_file
from hand_runtime.testing import require_ros2, spin_until

sys.path.insert(0, str(Path(__file__).parent / "fixtures"))
from hand_process import PREFIX, HandProcess, run_hand  # noqa: E402


def write(tmp_path: Path, text: str, name: str = "test.launch.yaml") -> str:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


def sleepers(tmp_path: Path, *extra_args: str) -> str:
    args = " ".join(extra_args)
    return write(tmp_path, f"""
        launch:
          - node: {{pkg: fakepkg, exec: sleeper, name: one, args: "{args}"}}
          - node: {{pkg: fakepkg, exec: sleeper, name: two, args: "{args}"}}
        """)


def test_nodes_output_is_prefixed_and_a_failed_node_is_reported(tmp_path):
    path = write(tmp_path, """
        launch:
          - node: {pkg: hand_bringup, exec: hand, name: helper, args: --help}
          - node: {pkg: hand_bringup, exec: hand, name: bad, args: run nonexistent_pkg x}
        """)
    result = run_hand("launch", path)
    assert result.returncode == 1  # like ros2 launch: a node failed
    assert "[helper] usage: hand" in result.stdout
    assert "[bad] hand: error: package 'nonexistent_pkg' not found" in result.stderr
    assert "[launch] helper exited with code 0" in result.stderr
    assert "[launch] bad exited with code 2" in result.stderr
    # The error line came out before the report of its node's exit.
    assert result.stderr.index("[bad] hand: error") < result.stderr.index("[launch] bad exited")


def test_all_nodes_succeeding_exits_0(tmp_path):
    path = write(tmp_path, """
        launch:
          - arg: {name: flag, default: --help}
          - node: {pkg: hand_bringup, exec: hand, args: $(var flag)}
          - node: {pkg: hand_bringup, exec: hand, args: $(var flag)}
        """)
    result = run_hand("launch", path)
    assert result.returncode == 0, result.stderr
    # Unnamed nodes are labelled by executable, made unique.
    assert "[hand] usage: hand" in result.stdout and "[hand-2] usage: hand" in result.stdout


def test_package_file_form_with_arguments_and_include():
    hand = HandProcess("launch", "fakepkg", "sleepers.launch.yaml", "tag:=blue")
    hand.wait_for("] ready", count=2)
    hand.signal(signal.SIGINT)
    assert hand.finish() == 0
    out = hand.output
    assert '[first] argv ["--tag", "blue", "--ros-args", "-r", "__node:=first"]' in out
    assert "[second] env from-second" in out  # node env, from the included file's arg
    assert "[launch] first exited with code 0" in out
    assert "[launch] second exited with code 0" in out


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_stop_signal_stops_every_node_cleanly(tmp_path, signum):
    hand = HandProcess("launch", sleepers(tmp_path))
    hand.wait_for("] ready", count=2)
    started = time.monotonic()
    hand.signal(signum)
    assert hand.finish() == 0
    assert time.monotonic() - started < 4
    for name in ("one", "two"):
        # Nodes are asked to stop with SIGINT, exactly once, whichever signal launch got.
        assert f"[{name}] got SIGINT 1" in hand.output
        assert f"[{name}] got SIGINT 2" not in hand.output
        assert f"[{name}] stopped" in hand.output
        assert f"[launch] {name} exited with code 0" in hand.output


def test_ctrl_c_in_a_terminal_reaches_each_node_once(tmp_path):
    # The tty delivers SIGINT to the nodes directly; hand launch must not add a second.
    hand = HandProcess("launch", sleepers(tmp_path), tty=True)
    hand.wait_for("] ready", count=2)
    hand.ctrl_c()
    hand.wait_for("exited with code", count=2)
    assert hand.finish() == 0
    assert hand.output.count("got SIGINT 1") == 2 and "got SIGINT 2" not in hand.output


def test_node_ignoring_sigint_gets_sigterm_after_the_timeout(tmp_path):
    hand = HandProcess("launch", sleepers(tmp_path, "--ignore", "SIGINT"))
    hand.wait_for("] ready", count=2)
    started = time.monotonic()
    hand.signal(signal.SIGINT)
    assert hand.finish() == 0  # they stopped when asked, if not at the first ask
    assert 4.5 < time.monotonic() - started < 10  # sigterm_timeout is 5 s
    assert hand.output.count("got SIGTERM 1") == 2


def test_repeated_signals_escalate_to_sigkill(tmp_path):
    hand = HandProcess("launch", sleepers(tmp_path, "--ignore SIGINT --ignore SIGTERM"))
    hand.wait_for("] ready", count=2)
    hand.signal(signal.SIGINT)
    hand.wait_for("got SIGINT 1", count=2)
    hand.signal(signal.SIGINT)  # second: SIGTERM now
    hand.wait_for("got SIGTERM 1", count=2)
    hand.signal(signal.SIGTERM)  # third: SIGKILL
    assert hand.finish() == 1  # a node that had to be killed counts as failed
    assert "[launch] one exited with code 137 (SIGKILL)" in hand.output
    assert "[launch] two exited with code 137 (SIGKILL)" in hand.output


def test_a_node_exiting_early_is_reported_and_the_others_keep_running(tmp_path):
    path = write(tmp_path, """
        launch:
          - node: {pkg: fakepkg, exec: sleeper, name: long}
          - node: {pkg: fakepkg, exec: sleeper, name: short, args: --exit 3}
        """)
    hand = HandProcess("launch", path)
    hand.wait_for("[launch] short exited with code 3")
    hand.wait_for("[long] ready")
    assert "[short] exiting 3" in "".join(hand.err)  # stderr stays stderr, prefixed
    assert hand.proc.poll() is None
    hand.signal(signal.SIGINT)
    assert hand.finish() == 1
    assert "[launch] long exited with code 0" in hand.output


def test_print_shows_the_commands(tmp_path):
    result = run_hand("launch", "-p", "fakepkg", "sleepers.launch.yaml")
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [
        "first: hand run fakepkg sleeper --tag none --ros-args -r __node:=first",
        "second: hand run fakepkg sleeper --ros-args -r __node:=second",
    ]


@pytest.mark.parametrize("text, args, message", [
    (None, ["/nonexistent/a.launch.yaml"], "launch file not found: /nonexistent/a.launch.yaml"),
    ("launch: [{node: {pkg: p, exec: e}", [], "invalid YAML"),
    ("launch: [{node: {pkg: fakepkg, exec: sleeper, colour: red}}]", [],
     "node: unknown key 'colour'"),
    ("launch: [{arg: {name: a, default: x}}]", ["b:=1"], "unknown launch argument 'b'"),
    ("launch: [{node: {pkg: fakepkg, exec: nope}}]", [],
     "no executable 'nope' in package 'fakepkg' (available: sleeper)"),
    ("launch: []", ["a:=1", "b"], "expected <file> or <package> <file>"),
])
def test_user_errors_exit_2_with_one_line_and_start_nothing(tmp_path, text, args, message):
    argv = args if text is None else [write(tmp_path, text), *args]
    result = run_hand("launch", *argv)
    assert result.returncode == 2
    assert result.stderr.startswith("hand: error: ") and message in result.stderr
    assert result.stderr.count("\n") == 1 and result.stdout == ""


def test_namespace_argument_moves_the_whole_hand(rt_node):
    """sim.launch.yaml namespace:=/left_hand: the sim and controller run as
    /left_hand/hand_sim and /left_hand/hand_control, with /left_hand/... topics and none
    under /hand."""
    from sensor_msgs.msg import JointState

    got = []
    rt_node.create_subscription(JointState, "/left_hand/joint_states", got.append, 10)
    hand = HandProcess("launch", "hand_bringup", "sim.launch.yaml", "namespace:=/left_hand",
                       "record:=false")
    try:
        nodes = lambda: {f"{ns}/{n}" for n, ns in rt_node.get_node_names_and_namespaces()}
        assert spin_until(rt_node, lambda: got and {"/left_hand/hand_sim",
                                                    "/left_hand/hand_control"} <= nodes(),
                          90), hand.output
        assert len(got[-1].name) == 23
        topics = {name for name, _ in rt_node.get_topic_names_and_types()}
        assert {"/left_hand/joint_targets", "/left_hand/tendon_forces",
                "/left_hand/estop"} <= topics
        assert not [t for t in topics if t.startswith("/hand/")], topics
    finally:
        hand.signal(signal.SIGINT)
        assert hand.finish(timeout=40) == 0, hand.output


GROUPS = """
    launch:
      - arg: {name: side, default: left_hand}
      - node: {pkg: fakepkg, exec: sleeper, name: top, output: screen, args: --exit 0}
      - group:
          scoped: true
          children:
            - push-ros-namespace: {namespace: $(var side)}
            - node: {pkg: fakepkg, exec: sleeper, name: plain, output: screen,
                     args: --exit 0}
            - node: {pkg: fakepkg, exec: sleeper, name: rel, namespace: arm, output: screen,
                     args: --exit 0}
            - node: {pkg: fakepkg, exec: sleeper, name: abs, namespace: /fixed,
                     output: screen, args: --exit 0}
            - group:
                - push_ros_namespace: {namespace: inner}
                - node: {pkg: fakepkg, exec: sleeper, name: nested, output: screen,
                         args: --exit 0}
            - include: {file: $(dirname)/included.launch.yaml}
      - node: {pkg: fakepkg, exec: sleeper, name: after, output: screen, args: --exit 0}
    """
INCLUDED = """
    launch:
      - node: {pkg: fakepkg, exec: sleeper, name: from_include, namespace: sub,
               output: screen, args: --exit 0}
    """


def _namespaces_in(argvs: list[list[str]]) -> dict[str, str | None]:
    """node name -> namespace, from each node's `-r __node:=` / `-r __ns:=`."""
    out = {}
    for argv in argvs:
        rules = dict(a.split(":=", 1) for a in argv if a.startswith("__"))
        out[rules["__node"]] = rules.get("__ns")
    return out


def test_groups_and_pushed_namespaces_match_real_ros2_launch(tmp_path):
    """The nodes of a file with groups, pushes, relative and absolute namespaces and an
    include get the namespaces real `ros2 launch` (Jazzy's launch_ros) gives them."""
    env = require_ros2()
    path = Path(write(tmp_path, GROUPS))
    write(tmp_path, INCLUDED, "included.launch.yaml")
    ours = {n.name: n.namespace for n in parse_launch_file(path).nodes}
    assert ours == {"top": None, "plain": "/left_hand", "rel": "/left_hand/arm",
                    "abs": "/fixed", "nested": "/left_hand/inner",
                    "from_include": "/left_hand/sub", "after": None}
    env = {**env, "AMENT_PREFIX_PATH": f"{PREFIX}{os.pathsep}{env['AMENT_PREFIX_PATH']}"}
    done = subprocess.run(["ros2", "launch", str(path)], env=env, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    argvs = [json.loads(line.split("argv ", 1)[1]) for line in done.stdout.splitlines()
             if "] argv [" in line]
    assert _namespaces_in(argvs) == ours, done.stdout

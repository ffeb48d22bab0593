"""`hand launch`: real child processes, real signals, output prefixes and exit codes."""

import signal
import sys
import textwrap
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "fixtures"))
from hand_process import HandProcess, run_hand  # noqa: E402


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

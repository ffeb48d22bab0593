"""The `hand` command itself: help that teaches, one-line errors, both ways to start it."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hand_bringup.cli import build_parser, main
from hand_runtime.cli_errors import UsageError
from hand_runtime.loopback import PROFILE_PATH

FIXTURE_PREFIX = Path(__file__).parent / "fixtures" / "prefix"

HAND_SCRIPT = Path(sys.executable).parent / "hand"  # the console script setup.py declares


def test_help_lists_each_command_with_examples():
    result = subprocess.run([sys.executable, "-m", "hand_bringup", "--help"],
                            capture_output=True, text=True, timeout=30)
    assert result.returncode == 0
    for command in build_parser().commands:
        assert f"\n    {command} " in result.stdout  # described in the command list
        assert f"  hand {command} " in result.stdout  # and shown in an example
    assert "hand run hand_sim sim_node" in result.stdout
    assert "hand launch hand_bringup example.launch.yaml" in result.stdout


@pytest.mark.parametrize("command", ["run", "launch"])
def test_each_command_has_help_with_examples(command, capsys):
    with pytest.raises(SystemExit) as exited:
        main([command, "--help"])
    assert exited.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: hand {command}") and "\nexamples:\n" in out


def test_console_script_runs():
    result = subprocess.run([str(HAND_SCRIPT), "run", "hand_bringup"],
                            capture_output=True, text=True, timeout=30)
    assert (result.returncode, result.stdout) == (0, "hand_bringup hand\n")


@pytest.mark.parametrize("argv, message", [
    ([], "no command given; choose one of: run, launch"),
    (["fly"], "argument <command>: invalid choice: 'fly'"),
    (["launch"], "the following arguments are required"),
    (["--bogus"], "unrecognized arguments: --bogus"),
])
def test_user_errors_are_one_line_and_exit_2(argv, message, capsys):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith(f"hand: error: {message}")
    assert captured.err.count("\n") == 1 and captured.out == ""


def test_usage_error_raised_by_a_command_is_reported(capsys, tmp_path):
    # Command modules raise hand_runtime.cli_errors.UsageError; main() reports it, also
    # for a command another package registers (hand_bag's `bag`).
    assert main(["run", "no_such_pkg", "x"]) == 2
    assert capsys.readouterr().err.startswith("hand: error: package 'no_such_pkg' not found")
    assert main(["bag", "info", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hand: error: ") and "missing" in err and err.count("\n") == 1
    assert issubclass(UsageError, Exception)


def test_help_says_what_the_runtime_is_and_how_dds_stays_local():
    """hand --help names rclpy, the loopback profile and how to opt in to the network."""
    result = subprocess.run([sys.executable, "-m", "hand_bringup", "--help"],
                            capture_output=True, text=True, timeout=30)
    text = " ".join(result.stdout.split())
    assert "runtime: rclpy" in text
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" in text and "ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET" in text


def _child_env(**extra):
    """The environment `hand run` gives a child (it prints it, then runs the sleeper),
    started from a shell that set none of the DDS variables."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("FASTRTPS_DEFAULT_PROFILES_FILE", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    env.update(AMENT_PREFIX_PATH=str(FIXTURE_PREFIX), **extra)
    done = subprocess.run([sys.executable, "-m", "hand_bringup", "run", "--prefix",
                           """sh -c 'env; exec "$0" "$@"'""", "fakepkg", "sleeper", "--exit",
                           "0"], env=env, capture_output=True, text=True, timeout=30)
    assert done.returncode == 0, done.stderr
    return dict(line.split("=", 1) for line in done.stdout.splitlines() if "=" in line)


def test_children_inherit_the_loopback_profile_unless_the_user_opts_out():
    """Nodes hand runs get the loopback Fast DDS profile; SUBNET or a profile of the
    user's own is left alone."""
    assert _child_env()["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(PROFILE_PATH)
    subnet = _child_env(ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in subnet
    own = _child_env(FASTRTPS_DEFAULT_PROFILES_FILE="/etc/my_profile.xml")
    assert own["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/etc/my_profile.xml"

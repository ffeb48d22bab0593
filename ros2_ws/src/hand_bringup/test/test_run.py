"""`hand run` and the executable lookup, with real processes and a real install prefix."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "fixtures"))
from hand_process import PREFIX, HandProcess, run_hand  # noqa: E402

from hand_bringup import executables  # noqa: E402
from hand_bringup.run_cli import exit_code  # noqa: E402
from hand_runtime.cli_errors import UsageError  # noqa: E402

BRINGUP_SOURCE = Path(__file__).resolve().parents[1]


def argv_printed(output: str) -> list[str]:
    line = next(line for line in output.splitlines() if line.startswith("argv "))
    return json.loads(line.removeprefix("argv "))


def test_runs_a_console_script_entry_point():
    result = run_hand("run", "hand_bringup", "hand", "--help")
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("usage: hand")


def test_entry_point_gets_its_name_as_argv0_and_args_unchanged():
    # tarfile.main's argparse names itself after sys.argv[0] and rejects the option.
    command = executables.Executable("x", "mytar", entry_point="tarfile:main").command(
        ["-l", "x.tar", "--no-such-option"])
    result = subprocess.run(command, capture_output=True, text=True, timeout=30)
    assert result.returncode == 2
    assert result.stderr.startswith("usage: mytar")
    assert "--no-such-option" in result.stderr


def test_args_and_ros_args_pass_through_unchanged_and_exit_code_returns():
    args = ["--exit", "3", "--", "x y", "--ros-args", "-p", "a:=1", "-r", "__ns:=/n", "--"]
    result = run_hand("run", "fakepkg", "sleeper", *args)
    assert result.returncode == 3
    assert argv_printed(result.stdout) == args
    assert "exiting 3" in result.stderr


def test_ament_prefix_executable_is_found_first(monkeypatch):
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(PREFIX))
    found = executables.find_executable("fakepkg", "sleeper")
    assert found.path == PREFIX / "lib/fakepkg/sleeper"
    assert found.command(["-x"]) == [str(PREFIX / "lib/fakepkg/sleeper"), "-x"]
    assert executables.list_executables("fakepkg") == {"fakepkg": ["sleeper"]}
    listing = executables.list_executables()
    assert listing["fakepkg"] == ["sleeper"]
    assert listing["hand_bringup"] == ["hand"]


def test_share_directories(monkeypatch):
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(PREFIX))
    assert executables.package_share_directory("fakepkg") == PREFIX / "share/fakepkg"
    # An editable install resolves to the source directory, where package.xml is.
    assert executables.package_share_directory("hand_bringup") == BRINGUP_SOURCE
    with pytest.raises(UsageError, match="package 'no_such_pkg' not found.*hand_bringup"):
        executables.package_share_directory("no_such_pkg")


def test_lists_executables_of_a_package():
    result = run_hand("run", "fakepkg")
    assert (result.returncode, result.stdout) == (0, "fakepkg sleeper\n")
    assert run_hand("run", "hand_bringup").stdout == "hand_bringup hand\n"


@pytest.mark.parametrize("args, message", [
    (["run"], "missing package name"),
    (["run", "no_such_pkg", "x"], "package 'no_such_pkg' not found (packages with executables:"),
    (["run", "fakepkg", "nope"], "no executable 'nope' in package 'fakepkg' (available: sleeper)"),
    (["run", "hand_bringup", "nope"], "no executable 'nope' in package 'hand_bringup' "
                                      "(available: hand)"),
    (["run", "fakepkg", "--ros-args"], "expected an executable name after 'fakepkg'"),
])
def test_user_errors_are_one_line_and_exit_2(args, message):
    result = run_hand(*args)
    assert result.returncode == 2
    assert result.stderr.startswith(f"hand: error: {message}")
    assert result.stderr.count("\n") == 1 and result.stdout == ""


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_stop_signals_are_forwarded_once(signum):
    hand = HandProcess("run", "fakepkg", "sleeper", PYTHONUNBUFFERED="1")
    hand.wait_for("ready")
    hand.signal(signum)
    assert hand.finish() == 0
    name = signal.Signals(signum).name
    assert f"got {name} 1" in hand.output and f"got {name} 2" not in hand.output
    assert "stopped" in hand.output


def test_ctrl_c_in_a_terminal_reaches_the_node_once():
    # The tty sends SIGINT to the node itself; hand run must not send it a second one.
    hand = HandProcess("run", "fakepkg", "sleeper", tty=True)
    hand.wait_for("ready")
    hand.ctrl_c()
    hand.wait_for("stopped")
    assert hand.finish() == 0
    assert "got SIGINT 1" in hand.output and "got SIGINT 2" not in hand.output


def test_exit_code_of_a_signalled_child_is_128_plus_signal():
    hand = HandProcess("run", "fakepkg", "sleeper", "--ignore", "SIGINT", PYTHONUNBUFFERED="1")
    hand.wait_for("ready")
    hand.proc.send_signal(signal.SIGINT)  # ignored by the node
    hand.wait_for("got SIGINT 1")
    assert hand.proc.poll() is None
    pid = int(next(ln for ln in hand.output.splitlines() if ln.startswith("pid ")).split()[1])
    os.kill(pid, signal.SIGKILL)
    assert hand.finish() == 128 + signal.SIGKILL
    assert exit_code(-signal.SIGINT) == 130 and exit_code(4) == 4

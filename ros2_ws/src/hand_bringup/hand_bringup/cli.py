"""The `hand` command: `ros2 run` / `ros2 launch` / `ros2 topic` / `ros2 service` without ROS 2.

The runtime is rclpy (ROS 2 Jazzy's, from the PyPI wheels or a sourced Jazzy). DDS stays on
the loopback interface: before anything joins DDS, `main` applies the workspace's Fast DDS
loopback profile (hand_runtime.loopback) unless the user set FASTRTPS_DEFAULT_PROFILES_FILE
or ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET; nodes started by `hand run` and `hand launch`
inherit that environment.

Adding a subcommand: write a module with ``register(subparsers) -> None`` that calls
``subparsers.add_parser(name, help=..., description=..., epilog=...)`` and
``set_defaults(func=handler)``, where ``handler(args) -> int`` returns the exit code and
raises ``hand_runtime.cli_errors.UsageError`` for anything the user got wrong; then add the module to
``_SUBCOMMAND_MODULES`` below.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from hand_runtime.cli_errors import UsageError


class Stopped(Exception):
    """SIGINT or SIGTERM ended a command; `hand` exits 128 + the signal number, quietly."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"stopped by signal {signum}")
        self.signum = signum


# Order is the order in `hand --help`. A module that is not installed (hand_bag without
# hand_bringup's siblings) is left out; `hand` works without it.
_SUBCOMMAND_MODULES = (
    "hand_bringup.run_cli",
    "hand_bringup.launch_cli",
    "hand_bringup.topic_cli",
    "hand_bringup.service_cli",
    "hand_bringup.node_cli",
    "hand_bringup.param_cli",
    "hand_bag.cli",
    "hand_bringup.grasp_cli",
    "hand_bringup.teleop_cli",
)

# Examples for `hand --help`, shown for the commands that are installed.
_EXAMPLES = {
    "run": [
        ("hand run hand_sim sim_node", "start one node (like ros2 run)"),
        ("hand run hand_sim sim_node --ros-args -p use_sim_time:=true -r __ns:=/left", ""),
        ("hand run hand_sim", "list the executables of a package"),
    ],
    "launch": [
        ("hand launch hand_bringup example.launch.yaml", "start a launch file (like ros2 launch)"),
        ("hand launch ./my.launch.yaml preset:=pupin", "... by path, with a launch argument"),
    ],
    "topic": [("hand topic --help", "list, echo and publish topics (like ros2 topic)")],
    "service": [("hand service --help", "list and call services (like ros2 service)")],
    "node": [("hand node list", "nodes on the domain, ROS 2 ones too (like ros2 node list)"),
             ("hand node info /hand/hand_sim", "its topics, services and actions")],
    "param": [("hand param get /hand/hand_sim scene", "a node's parameters (like ros2 param)"),
              ("hand param dump /hand/hand_sim", "all of them, as a params file")],
    "bag": [("hand bag record -o run1", "record every topic to MCAP (like ros2 bag)")],
    "grasp": [("hand grasp power", "send a named grasp to the controller")],
    "teleop": [("hand teleop", "drive the hand from the keyboard (terminal UI)")],
}


def _epilog(commands: list[str]) -> str:
    lines = ["examples:"]
    for command in commands:
        for example, what in _EXAMPLES.get(command, []):
            lines.append(f"  {example:<46} {what}".rstrip())
    lines += ["", "Each command has its own --help, with more examples.", "", RUNTIME_NOTE]
    return "\n".join(lines)


RUNTIME_NOTE = """\
runtime: rclpy (ROS 2 Jazzy; the PyPI wheels on Fast DDS, or a sourced Jazzy with its RMW).
DDS stays on this machine by default: hand sets FASTRTPS_DEFAULT_PROFILES_FILE to the
workspace's loopback profile (UDP on 127.0.0.1, shared memory) before joining DDS, and the
nodes it runs inherit it. To reach other machines set ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET,
or FASTRTPS_DEFAULT_PROFILES_FILE to a profile of your own. ROS_DOMAIN_ID picks the domain."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports mistakes as one `hand: error:` line instead of usage + exit."""

    commands: list[str] = []  # the subcommands registered, in --help order

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see '{self.prog} --help')")


def build_parser() -> _Parser:
    """The full `hand` argument parser, with every subcommand module that is installed."""
    parser = _Parser(
        prog="hand",
        description="Run the Pupin hand's ROS 2 nodes, with or without ROS 2 installed. "
                    "The commands mirror the ros2 CLI.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    subparsers = parser.add_subparsers(dest="command", metavar="<command>")
    for module_name in _SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise  # the module exists but is broken: that is a bug to show, not hide
            continue
        module.register(subparsers)
    parser.commands = list(subparsers.choices)
    parser.epilog = _epilog(parser.commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `hand` console script; returns the exit code."""
    from hand_runtime.loopback import apply_loopback_default

    apply_loopback_default()  # before rclpy.init, here or in a child that inherits it
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        func = getattr(args, "func", None)
        if func is None:
            choices = ", ".join(parser.commands)
            raise UsageError(f"no command given; choose one of: {choices} (see 'hand --help')")
        return int(func(args))
    except UsageError as exc:
        print(f"hand: error: {exc}", file=sys.stderr)
        return 2
    except Stopped as stop:
        return 128 + stop.signum  # as a shell reports a command a signal ended
    except KeyboardInterrupt:
        return 130  # Ctrl-C in a command without its own handling: quiet, like a shell
    except BrokenPipeError:
        # `hand ... | head`: the reader left; nothing more to say. Point stdout at
        # devnull so the interpreter's final flush does not raise again.
        sys.stdout = open("/dev/null", "w")  # noqa: SIM115
        return 0


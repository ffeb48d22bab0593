"""`hand launch <file> [name:=value ...]`: start the nodes of a YAML launch file, like
`ros2 launch`, each in its own process, with its output prefixed by its name.

Stopping: the first SIGINT or SIGTERM sends SIGINT to every node (unless they already got
it from the terminal's Ctrl-C), a node still running after ``sigterm_timeout`` gets SIGTERM,
after ``sigkill_timeout`` more SIGKILL; another SIGINT/SIGTERM skips to the next step. A node
that exits is reported as ``[launch] <name> exited with code N``; the others keep running,
as in `ros2 launch`. The exit code is 1 when a node failed (exited non-zero before it was
asked to stop, or had to be killed), else 0.
"""

from __future__ import annotations

import argparse
import itertools
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from hand_bringup import executables
from hand_bringup.launch_file import NodeSpec, parse_launch_file
from hand_bringup.run_cli import exit_code, signals_blocked, spawn, wait_signal
from hand_runtime.cli_errors import UsageError

SIGTERM_TIMEOUT_S = 5.0  # the defaults of ros2 launch's sigterm_timeout / sigkill_timeout
SIGKILL_TIMEOUT_S = 5.0

_print_lock = threading.Lock()  # one line at a time, whichever node or stream it is from


def _say(line: str, stream: IO[str] | None = None) -> None:
    stream = stream or sys.stderr
    with _print_lock:
        stream.write(line if line.endswith("\n") else line + "\n")
        stream.flush()


def _pump(pipe: IO[bytes], label: str, stream: IO[str]) -> None:
    """Copy a child's output line by line, each line prefixed with the node's label."""
    with pipe:
        for raw in iter(pipe.readline, b""):
            _say(f"[{label}] " + raw.decode("utf-8", errors="replace"), stream)


@dataclass
class _Child:
    label: str
    command: list[str]
    env: dict[str, str]
    proc: subprocess.Popen | None = None
    pumps: list[threading.Thread] = field(default_factory=list)
    done: bool = False


def _signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:  # e.g. a real-time signal, which has no name
        return f"signal {signum}"


def _labels(nodes: Sequence[NodeSpec]) -> list[str]:
    """Node labels, made unique with -2, -3, ... so every output line says who wrote it."""
    seen: dict[str, int] = {}
    labels = []
    for node in nodes:
        seen[node.label] = seen.get(node.label, 0) + 1
        labels.append(node.label if seen[node.label] == 1 else f"{node.label}-{seen[node.label]}")
    return labels


def launch(nodes: Sequence[NodeSpec], sigterm_timeout: float = SIGTERM_TIMEOUT_S,
           sigkill_timeout: float = SIGKILL_TIMEOUT_S) -> int:
    """Run ``nodes`` until all have exited or a stop signal ended them; return the exit code.

    Raises UsageError, before anything starts, when a package or executable is unknown.
    """
    children = []
    for node, label in zip(nodes, _labels(nodes), strict=True):
        command = executables.find_executable(node.package, node.executable).command(node.argv())
        # Unbuffered, so a node's lines appear when it prints them, not when it exits.
        env = {**os.environ, "PYTHONUNBUFFERED": "1", **dict(node.env)}
        children.append(_Child(label, command, env))

    failed = False
    with signals_blocked():
        # Start every process before any output thread: a fork while other threads run
        # is what makes Popen's preexec_fn unsafe.
        for child in children:
            try:
                child.proc = spawn(child.command, env=child.env, stdin=subprocess.DEVNULL,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE)
            except OSError as exc:
                _say(f"[launch] {child.label} failed to start: {exc}")
                child.done, failed = True, True
                continue
            _say(f"[launch] {child.label} started with pid {child.proc.pid}")
        for child in children:
            if child.proc is not None:
                for pipe, stream in ((child.proc.stdout, sys.stdout),
                                     (child.proc.stderr, sys.stderr)):
                    thread = threading.Thread(target=_pump, args=(pipe, child.label, stream),
                                              daemon=True)
                    thread.start()
                    child.pumps.append(thread)

        stage = 0  # 0 running, 1 SIGINT sent, 2 SIGTERM sent, 3 SIGKILL sent
        deadline: float | None = None

        def escalate(skip_sigint: bool = False) -> None:
            nonlocal stage, deadline
            stage += 1
            signum, deadline = {
                1: (signal.SIGINT, time.monotonic() + sigterm_timeout),
                2: (signal.SIGTERM, time.monotonic() + sigkill_timeout),
            }.get(stage, (signal.SIGKILL, None))
            if stage == 1 and skip_sigint:
                return
            for child in children:
                if not child.done and child.proc is not None and child.proc.poll() is None:
                    child.proc.send_signal(signum)

        while not all(child.done for child in children):
            timeout = 1.0 if deadline is None else min(1.0, deadline - time.monotonic())
            stop = wait_signal(timeout)
            for child in children:
                if child.done or child.proc is None or child.proc.poll() is None:
                    continue
                child.done = True
                for thread in child.pumps:
                    thread.join(timeout=1.0)  # its last lines first, then the report
                code = child.proc.returncode
                if (code != 0 and stage == 0) or code == -signal.SIGKILL:
                    failed = True
                how = f" ({_signal_name(-code)})" if code < 0 else ""
                _say(f"[launch] {child.label} exited with code {exit_code(code)}{how}")
            if stop is not None and stage < 3:
                escalate(skip_sigint=stop.signum == signal.SIGINT and stop.reached_children())
            elif deadline is not None and time.monotonic() >= deadline:
                escalate()
    return 1 if failed else 0


def _find_in_package(package: str, file_name: str) -> Path:
    """`ros2 launch <package> <file>`: the file of that name anywhere in the share dir."""
    share = executables.package_share_directory(package)
    found = []
    for root, dirs, files in os.walk(share):
        # Skip what only a source directory (an editable install's share) holds.
        dirs[:] = sorted(d for d in dirs if not d.startswith(".") and d != "__pycache__"
                         and not d.endswith(".egg-info"))
        if file_name in files:
            found.append(Path(root) / file_name)
    if not found:
        raise UsageError(f"file '{file_name}' not found in package '{package}' ({share})")
    if len(found) > 1:
        raise UsageError(f"several files named '{file_name}' in package '{package}': "
                         f"{', '.join(map(str, found))}; give the path instead")
    return found[0]


def _main(args: argparse.Namespace) -> int:
    words: list[str] = args.words
    names = list(itertools.takewhile(lambda w: ":=" not in w, words))
    if not 1 <= len(names) <= 2 or any(":=" not in w for w in words[len(names):]):
        raise UsageError("expected <file> or <package> <file>, then name:=value launch "
                         "arguments (see 'hand launch --help')")
    path = Path(names[0]) if len(names) == 1 else _find_in_package(*names)
    arguments = dict(w.split(":=", 1) for w in words[len(names):])
    description = parse_launch_file(path, arguments)
    if args.print:  # as `hand run` commands: readable, and they can be pasted to a shell
        for node, label in zip(description.nodes, _labels(description.nodes), strict=True):
            executables.find_executable(node.package, node.executable)  # must exist
            words = ["hand", "run", node.package, node.executable, *node.argv()]
            print(f"{label}: {shlex.join(words)}")
        return 0
    if not description.nodes:
        _say(f"[launch] {path} starts no nodes")
        return 0
    return launch(description.nodes)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `hand launch` to the `hand` command."""
    parser = subparsers.add_parser(
        "launch",
        usage="hand launch [-h] [-p] (<file> | <package> <file>) [name:=value ...]",
        help="start the nodes of a YAML launch file (like ros2 launch)",
        description="Start the nodes of a ROS 2 YAML launch file (the launch_yaml format "
                    "`ros2 launch` reads: arg, let, node, include, group, "
                    "push-ros-namespace; $(var), $(env), $(find-pkg-share), $(dirname)), "
                    "each node in its own process with its output prefixed by [<name>]. "
                    "Ctrl-C stops them all: SIGINT, then "
                    f"SIGTERM after {SIGTERM_TIMEOUT_S:g} s, then SIGKILL. Exits 1 if a node "
                    "failed. The nodes run on rclpy and inherit this environment: DDS on "
                    "loopback (the workspace's Fast DDS profile) unless "
                    "ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET or FASTRTPS_DEFAULT_PROFILES_FILE "
                    "says otherwise.",
        epilog="examples:\n"
               "  hand launch hand_bringup example.launch.yaml\n"
               "  hand launch hand_bringup example.launch.yaml preset:=pupin\n"
               "  hand launch hand_bringup sim.launch.yaml namespace:=/left_hand   "
               "a second hand\n"
               "  hand launch ./my.launch.yaml use_sim_time:=true\n"
               "  hand launch -p hand_bringup example.launch.yaml   show the commands only",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("-p", "--print", action="store_true",
                        help="print each node's command line instead of starting it")
    parser.add_argument("words", nargs="+", metavar="<file> | <package> <file>",
                        help="a launch file path, or a package and the name of a launch file "
                             "in its share directory, then launch arguments name:=value")
    parser.set_defaults(func=_main)

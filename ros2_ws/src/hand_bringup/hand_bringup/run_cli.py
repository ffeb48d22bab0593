"""`hand run <package> <executable> [args...]`, like `ros2 run`; and the child-process helpers
that `hand launch` shares.

Signals: the parent blocks SIGINT/SIGTERM/SIGCHLD and waits for them with sigtimedwait, so it
sees who sent each one. A Ctrl-C typed in the terminal is sent by the kernel to the whole
foreground process group, children included, so it is not sent to them a second time (a
second SIGINT makes many nodes abort their clean shutdown). A SIGINT from `kill`, or any
SIGTERM, reaches the parent only, so it is forwarded.
"""

from __future__ import annotations

import argparse
import shlex
import signal
import subprocess
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from hand_bringup import executables
from hand_runtime.cli_errors import UsageError

STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})
_WAITED = STOP_SIGNALS | {signal.SIGCHLD}  # SIGCHLD wakes the wait when a child exits
_SI_KERNEL = 0x80  # si_code of a signal the kernel generated itself (a tty's ^C, ^\)


@dataclass(frozen=True)
class StopRequest:
    """A SIGINT or SIGTERM that reached this process."""

    signum: int
    from_terminal: bool  # sent by the tty to the whole foreground group, children included

    def reached_children(self) -> bool:
        """Whether children in our process group already received this signal."""
        return self.from_terminal


@contextmanager
def signals_blocked() -> Iterator[None]:
    """Block SIGINT/SIGTERM/SIGCHLD so that :func:`wait_signal` receives them."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _WAITED)
    try:
        yield
    finally:
        # A stop signal that arrived after the last wait would otherwise fire as soon as
        # it is unblocked, e.g. as a KeyboardInterrupt after the command has finished.
        while STOP_SIGNALS & signal.sigpending():
            signal.sigwait(STOP_SIGNALS)
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _unblock_in_child() -> None:
    # The signal mask survives fork and exec: without this the node could not be stopped.
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _WAITED)


def spawn(cmd: Sequence[str], **popen_kwargs: Any) -> subprocess.Popen:
    """Start ``cmd`` with the signals that :func:`signals_blocked` blocks unblocked again."""
    return subprocess.Popen(list(cmd), preexec_fn=_unblock_in_child, **popen_kwargs)


def wait_signal(timeout: float) -> StopRequest | None:
    """Wait up to ``timeout`` s for a child to exit or a stop signal; return the latter."""
    info = signal.sigtimedwait(_WAITED, max(timeout, 0.0))
    if info is None or info.si_signo == signal.SIGCHLD:
        return None
    return StopRequest(info.si_signo, info.si_code == _SI_KERNEL)


def exit_code(returncode: int) -> int:
    """A child's status as a shell reports it: killed by signal N -> 128 + N."""
    return 128 - returncode if returncode < 0 else returncode


def run(package: str, executable: str, argv: Sequence[str] = (),
        prefix: Sequence[str] = ()) -> int:
    """Run ``executable`` of ``package`` with ``argv`` until it exits; return its exit code.

    SIGINT and SIGTERM sent to this process are forwarded to the child.
    """
    command = [*prefix, *executables.find_executable(package, executable).command(argv)]
    with signals_blocked():
        child = spawn(command)
        while child.poll() is None:
            stop = wait_signal(1.0)
            if stop is not None and not stop.reached_children():
                child.send_signal(stop.signum)
    return exit_code(child.returncode)


def _main(args: argparse.Namespace) -> int:
    # One REMAINDER positional instead of package/executable/args: argparse lets a
    # positional before a REMAINDER swallow a "--", and the args must pass unchanged.
    if not args.words:
        raise UsageError("missing package name (see 'hand run --help')")
    package, executable, *argv = [*args.words, None][:2] + args.words[2:]
    if executable is None:
        for name in executables.list_executables(package)[package]:
            print(f"{package} {name}")
        return 0
    if executable.startswith("-"):
        raise UsageError(f"expected an executable name after '{package}', got '{executable}' "
                         "(see 'hand run --help')")
    return run(package, executable, argv, shlex.split(args.prefix or ""))


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `hand run` to the `hand` command."""
    parser = subparsers.add_parser(
        "run",
        usage="hand run [-h] [--prefix CMD] <package> [<executable> [args ...]]",
        help="run an executable of a package (like ros2 run)",
        description="Run an executable of a package, like `ros2 run`. Executables are found "
                    "in the ament index of AMENT_PREFIX_PATH (<prefix>/lib/<package>/), "
                    "then among the console_scripts of the installed Python package. "
                    "Everything after the executable, --ros-args included, is passed to it "
                    "unchanged; SIGINT and SIGTERM are forwarded to it and its exit code is "
                    "returned.",
        epilog="examples:\n"
               "  hand run hand_sim                list the executables of hand_sim\n"
               "  hand run hand_sim sim_node --help\n"
               "  hand run hand_sim sim_node --ros-args -p use_sim_time:=true "
               "-r __node:=sim\n"
               "  hand run --prefix 'nice -n 10' hand_sim sim_node",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--prefix", metavar="CMD",
                        help="prefix the command with CMD, e.g. 'gdb --args' (like ros2 run)")
    parser.add_argument("words", nargs=argparse.REMAINDER,
                        metavar="<package> [<executable> [args ...]]",
                        help="package name (e.g. hand_sim), executable name (e.g. sim_node; "
                             "omit it to list them) and its arguments, --ros-args included")
    parser.set_defaults(func=_main)

"""Helpers for tests that run real nodes in real processes (like launch_testing)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from typing import Any, Callable


def wait_for(predicate: Callable[[], bool], timeout: float, interval: float = 0.02) -> bool:
    """Poll `predicate` until it holds or `timeout` seconds pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()


def spin_until(node: Any, predicate: Callable[[], bool], timeout: float) -> bool:
    """Spin `node` until `predicate` holds or `timeout` seconds pass."""
    import rclpy

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        rclpy.spin_once(node, timeout_sec=0.02)
    return predicate()


def call_service(node: Any, client: Any, request: Any, timeout: float = 10.0) -> Any:
    """Call a service and spin `node` until its response arrives (None on a timeout)."""
    import rclpy

    if not client.wait_for_service(timeout_sec=timeout):
        return None
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    return future.result() if future.done() else None


# The child starts with SIGINT and SIGTERM at their defaults and unblocked, whatever the
# test process has (dispositions set to ignore and the signal mask survive fork and exec):
# a launcher that inherited an ignored SIGINT never stops on one (ros2 launch does not).
_CLEAN_SIGNALS_EXEC = (
    "import os, signal, sys\n"
    "signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})\n"
    "signal.signal(signal.SIGINT, signal.SIG_DFL)\n"
    "signal.signal(signal.SIGTERM, signal.SIG_DFL)\n"
    "os.execvp(sys.argv[1], sys.argv[1:])\n")


class NodeProcess:
    """A child process (`python -m module args` or any argv), stopped with SIGINT on exit."""

    def __init__(self, argv: list[str], env: dict[str, str] | None = None) -> None:
        self.argv = argv
        self.env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
        self.proc: subprocess.Popen | None = None
        self._lines: list[str] = []
        self._reader: threading.Thread | None = None

    @property
    def output(self) -> str:
        """Everything the process printed so far (stdout and stderr)."""
        return "".join(self._lines)

    @classmethod
    def module(cls, module: str, *args: str, env: dict[str, str] | None = None) -> "NodeProcess":
        return cls([sys.executable, "-m", module, *args], env)

    def __enter__(self) -> "NodeProcess":
        # A session of its own: a launcher killed after a timeout takes its nodes with it,
        # instead of leaving them to publish into the tests that follow.
        self.proc = subprocess.Popen([sys.executable, "-c", _CLEAN_SIGNALS_EXEC, *self.argv],
                                     env=self.env, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True)
        # Drain the pipe as it fills, or a chatty child would block on a full pipe.
        self._reader = threading.Thread(target=self._drain, daemon=True)
        self._reader.start()
        return self

    def _drain(self) -> None:
        assert self.proc is not None and self.proc.stdout is not None
        for line in self.proc.stdout:
            self._lines.append(line)

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    def stop(self, timeout: float = 10.0, group: bool = False) -> int:
        """SIGINT, then SIGKILL after `timeout`; the exit code. Whatever of its process
        group is left then (a killed launcher's nodes) is killed too.

        group=True sends the SIGINT to the whole process group, as a terminal's Ctrl-C
        does: `ros2 run` ignores a SIGINT of its own and waits for its child to get one."""
        assert self.proc is not None
        if self.proc.poll() is None:
            if group:
                os.killpg(self.proc.pid, signal.SIGINT)
            else:
                self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass  # nothing left
        if self._reader is not None:
            self._reader.join(timeout=5)
        return self.proc.returncode


# -- a real ROS 2 Jazzy as a test peer ------------------------------------------------------
JAZZY_ENV_VAR = "HAND_ROS2_JAZZY"  # a folder with activate.sh (the Makefile sets it)
JAZZY_VENV_VAR = "HAND_ROS2_JAZZY_VENV"  # the peer's own venv, without the rclpy wheels
REQUIRE_ENV_VAR = "HAND_REQUIRE_ROS2"  # CI: a missing Jazzy fails instead of skipping


def ros2_environment() -> tuple[dict[str, str] | None, str]:
    """The environment of a real ROS 2 Jazzy for child processes, and why not if None.

    Either $HAND_ROS2_JAZZY/activate.sh is sourced on top of the peer's own venv
    ($HAND_ROS2_JAZZY_VENV: CPython 3.11 without the rclpy wheels, whose bootstrapper and
    a sourced Jazzy would mix two librcl.so), or this process already runs with Jazzy
    sourced. The environment never carries this venv's Fast DDS profile or wheels."""
    root = os.environ.get(JAZZY_ENV_VAR, "").strip()
    if root:
        activate = os.path.join(root, "activate.sh")
        if not os.path.isfile(activate):
            return None, f"{JAZZY_ENV_VAR}={root} has no activate.sh"
        venv = os.environ.get(JAZZY_VENV_VAR, "").strip()
        if not venv or not os.path.isfile(os.path.join(venv, "bin", "python")):
            return None, (f"{JAZZY_VENV_VAR}={venv!r} is not a venv for the Jazzy peer "
                          "(make setup makes .venv-jazzy)")
        bindir = os.path.join(venv, "bin")
        script = (f'export PATH="{bindir}:$PATH" VIRTUAL_ENV="{os.path.dirname(bindir)}"; '
                  f'source "{activate}" >&2 && env -0')
        done = subprocess.run(["bash", "-c", script], capture_output=True, timeout=120,
                              env=_without_wheels(os.environ))
        if done.returncode != 0:
            return None, f"sourcing {activate} failed: {done.stderr.decode()[-300:]}"
        env = dict(item.split("=", 1) for item in done.stdout.decode().split("\0") if "=" in item)
    elif os.environ.get("ROS_DISTRO") == "jazzy" and os.environ.get("AMENT_PREFIX_PATH"):
        env = dict(os.environ)
    else:
        return None, (f"no ROS 2 Jazzy: set {JAZZY_ENV_VAR} to a folder with activate.sh "
                      "(make test does when one is next to the checkout) or source Jazzy")
    env.update(ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", "0"),
               RMW_IMPLEMENTATION="rmw_cyclonedds_cpp", PYTHONUNBUFFERED="1",
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return env, ""


def _without_wheels(environ: Any) -> dict[str, str]:
    """This process's environment less what belongs to our venv's wheels: their library
    path and bootstrap marker, our Fast DDS profile, our venv."""
    env = {k: v for k, v in environ.items()
           if k not in ("CYCLONEDDS_URI", "FASTRTPS_DEFAULT_PROFILES_FILE", "VIRTUAL_ENV",
                        "PYTHONPATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE")
           and not k.startswith("ROS_PYTHON")}
    paths = [p for p in env.get("LD_LIBRARY_PATH", "").split(":")
             if p and not p.startswith(sys.prefix)]
    env.pop("LD_LIBRARY_PATH", None)
    if paths:
        env["LD_LIBRARY_PATH"] = ":".join(paths)
    return env


# What rmw_cyclonedds logs for an endpoint whose user data lacks a valid type hash.
PARSE_WARNING = "Failed to parse type hash"


def require_ros2() -> dict[str, str]:
    """The Jazzy environment (see ros2_environment), or skip the test with the reason; a
    failure instead when HAND_REQUIRE_ROS2=1, so CI cannot pass by skipping."""
    import pytest

    env, why = ros2_environment()
    if env is None:
        if os.environ.get(REQUIRE_ENV_VAR) == "1":
            pytest.fail(f"{REQUIRE_ENV_VAR}=1 but {why}")
        pytest.skip(why)
    return env


def run_ros2(node: Any, env: dict[str, str], args: list[str], timeout: float = 60.0,
             check: bool = True) -> str:
    """Run `ros2 <args>` while spinning `node` (it must answer the CLI); its output. Fails
    on a nonzero exit (unless check=False) and on a type hash parse warning."""
    import rclpy

    proc = subprocess.Popen(["ros2", *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.02)
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        proc.wait(10)
    reader.join(5)
    out = "".join(lines)
    assert PARSE_WARNING not in out, out
    if check:
        assert proc.returncode == 0, f"ros2 {' '.join(args)} exited {proc.returncode}:\n{out}"
    return out

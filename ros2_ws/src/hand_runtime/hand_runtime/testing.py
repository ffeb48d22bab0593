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
    import hand_runtime

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        hand_runtime.spin_once(node, timeout_sec=0.02)
    return predicate()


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

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT, then SIGKILL after `timeout`; the exit code. Whatever of its process
        group is left then (a killed launcher's nodes) is killed too."""
        assert self.proc is not None
        if self.proc.poll() is None:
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
REQUIRE_ENV_VAR = "HAND_REQUIRE_ROS2"  # CI: a missing Jazzy fails instead of skipping


def ros2_environment() -> tuple[dict[str, str] | None, str]:
    """The environment of a real ROS 2 Jazzy for child processes, and why not if None.

    Either $HAND_ROS2_JAZZY/activate.sh is sourced (on top of this interpreter's venv,
    as rclpy needs this CPython), or this process already runs with Jazzy sourced."""
    root = os.environ.get(JAZZY_ENV_VAR, "").strip()
    if root:
        activate = os.path.join(root, "activate.sh")
        if not os.path.isfile(activate):
            return None, f"{JAZZY_ENV_VAR}={root} has no activate.sh"
        bindir = os.path.dirname(sys.executable)
        script = (f'export PATH="{bindir}:$PATH" VIRTUAL_ENV="{os.path.dirname(bindir)}"; '
                  f'source "{activate}" >&2 && env -0')
        done = subprocess.run(["bash", "-c", script], capture_output=True, timeout=120,
                              env={k: v for k, v in os.environ.items()
                                   if k not in ("CYCLONEDDS_URI", "HAND_RMW")})
        if done.returncode != 0:
            return None, f"sourcing {activate} failed: {done.stderr.decode()[-300:]}"
        env = dict(item.split("=", 1) for item in done.stdout.decode().split("\0") if "=" in item)
    elif os.environ.get("ROS_DISTRO") == "jazzy" and os.environ.get("AMENT_PREFIX_PATH"):
        env = dict(os.environ)
    else:
        return None, (f"no ROS 2 Jazzy: set {JAZZY_ENV_VAR} to a folder with activate.sh "
                      "(make test does when one is next to the checkout) or source Jazzy")
    tag = os.environ.get("HAND_TEST_DDS_TAG")
    if tag:  # the test session's discovery tag (see the root conftest.py), after Jazzy's
        env["CYCLONEDDS_URI"] = ",".join(filter(None, [
            env.get("CYCLONEDDS_URI", ""),
            f'<CycloneDDS><Domain Id="any"><Discovery><Tag>{tag}</Tag></Discovery>'
            "</Domain></CycloneDDS>"]))
    env.update(ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", "0"),
               RMW_IMPLEMENTATION="rmw_cyclonedds_cpp", PYTHONUNBUFFERED="1",
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("HAND_RMW", None)
    return env, ""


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
    import hand_runtime

    proc = subprocess.Popen(["ros2", *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        hand_runtime.spin_once(node, timeout_sec=0.02)
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        proc.wait(10)
    reader.join(5)
    out = "".join(lines)
    assert PARSE_WARNING not in out, out
    if check:
        assert proc.returncode == 0, f"ros2 {' '.join(args)} exited {proc.returncode}:\n{out}"
    return out


def sample_message(cls: Any, depth: int = 0) -> Any:
    """A message of our class `cls` with every field set to a non-default value (nested
    messages filled, sequences of two), to prove a round trip carries each field."""
    from rosbags.typesys.base import Nodetype

    from hand_runtime.messages import registry

    values = {}
    for i, (field, (kind, rest)) in enumerate(registry().store.fielddefs[cls.__msgtype__][1]):
        values[field] = _sample(kind, rest, i, depth)
    return cls(**values)


def _sample(kind: Any, rest: Any, i: int, depth: int) -> Any:
    from rosbags.typesys.base import Nodetype

    from hand_runtime.messages import msg_type

    if kind == Nodetype.BASE:
        base = rest[0]
        if base == "bool":
            return True
        if base == "string":
            return f"s{i}"[: rest[1] or None]
        if base.startswith("float"):
            return 0.5 + i
        return (i + 1) % 100
    if kind == Nodetype.NAME:
        return sample_message(msg_type(rest), depth + 1)
    (inner_kind, inner), length = rest
    count = length if kind == Nodetype.ARRAY else (0 if depth > 2 else 2)
    return [_sample(inner_kind, inner, i + j, depth + 1) for j in range(count)]

"""run_node, the entry point every node shares: --help without DDS, one-line errors with exit
2 for bad arguments, exit 0 on SIGINT and SIGTERM wherever the signal lands."""

import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from hand_runtime.testing import NodeProcess, wait_for

TINY = str(Path(__file__).with_name("tiny_node.py"))


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, TINY, *args], capture_output=True, text=True,
                          timeout=60)


def test_help_lists_parameters_and_exits_0():
    """--help prints the declared parameters and the loopback rule, exit 0."""
    done = run("--help")
    assert done.returncode == 0, done.stderr
    assert "count" in done.stdout and "an int parameter" in done.stdout
    assert "loopback" in done.stdout


@pytest.mark.parametrize("args, says", [
    (["--ros-args", "-p", "count:=2.5"], "count"),          # wrong type for an int parameter
    (["--ros-args", "-p"], "parse"),                          # -p without a value
    (["--ros-args", "--log-level", "loud"], "log"),           # no such log level
])
def test_bad_arguments_exit_2_with_one_line(args, says):
    """rclpy's own argument and parameter-type errors become one line and exit 2, not a
    traceback and exit 1."""
    done = run(*args)
    assert done.returncode == 2, (done.returncode, done.stderr[-2000:])
    assert "Traceback" not in done.stderr, done.stderr
    assert "tiny_node: error:" in done.stderr and says in done.stderr.lower(), done.stderr


def test_twenty_signals_twenty_clean_exits():
    """SIGINT and SIGTERM, 10 of each, at random moments of a 1 kHz publish/take loop: exit
    0 every time, no traceback (the old handler raised KeyboardInterrupt inside rclpy's
    take and exited 1 with "Unable to convert call argument")."""
    rng = random.Random(19)
    codes = []
    for i in range(20):
        sig = signal.SIGINT if i % 2 == 0 else signal.SIGTERM
        with NodeProcess([sys.executable, TINY]) as proc:
            assert wait_for(lambda: "tiny is up" in proc.output, 30), proc.output
            wait_for(lambda: False, rng.uniform(0.0, 0.3))
            proc.proc.send_signal(sig)
            proc.proc.wait(timeout=20)
        codes.append(proc.proc.returncode)
        assert "Traceback" not in proc.output, proc.output[-3000:]
    assert codes == [0] * 20, codes


def test_a_signal_while_the_node_is_built_is_a_clean_exit():
    """SIGINT or SIGTERM while __init__ still subscribes (the recorder's start-up): exit 0 and
    no error line. rclpy's handler invalidates the context, so the next create_subscription
    raises; that is the stop, not a configuration error (was exit 2, "rcl node's context
    is invalid", in 9 of 60 recorder shutdowns)."""
    rng = random.Random(26)
    results = []
    for i in range(10):
        sig = signal.SIGINT if i % 2 == 0 else signal.SIGTERM
        with NodeProcess([sys.executable, TINY, "--ros-args", "-p", "build_topics:=3000"]) as proc:
            assert wait_for(lambda: "tiny is building" in proc.output, 30), proc.output
            wait_for(lambda: False, rng.uniform(0.0, 0.2))
            building = "tiny is up" not in proc.output
            proc.proc.send_signal(sig)
            proc.proc.wait(timeout=20)
        results.append((proc.proc.returncode, building))
        assert "error" not in proc.output.lower() and "Traceback" not in proc.output, \
            proc.output[-3000:]
    assert [code for code, _ in results] == [0] * 10, results
    assert sum(building for _, building in results) >= 5, results  # the case was exercised

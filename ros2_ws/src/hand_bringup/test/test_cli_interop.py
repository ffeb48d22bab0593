"""The real `ros2` CLI of a ROS 2 Jazzy (rclpy on rmw_cyclonedds_cpp, from its own
environment) with our nodes and `hand` tools on wheel rclpy (Fast DDS, loopback profile).

Across vendors (Cyclone <-> Fast DDS) it lists, echoes, measures (`topic hz`) and publishes
to the sim, and `hand` and `ros2` exchange messages. Services and parameters do not cross
DDS vendors: rmw_cyclonedds puts the request id inside the request payload, rmw_fastrtps
beside it (ros2/rmw_cyclonedds#184, open; #577: a Cyclone ListParameters request can make
a Fast DDS server misread it and grow without bound). So `ros2 service call` and `ros2
param` drive the same sim code run the way a sourced Jazzy runs it (its rclpy, on Cyclone;
our packages from this source tree), and `hand service` / `hand param` (on the wheel sim)
must print what `ros2` prints. Skipped with one reason where no ROS 2 Jazzy is available
(hand_runtime.testing.require_ros2); HAND_REQUIRE_ROS2=1 (CI) makes that a failure."""

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from hand_runtime.testing import PARSE_WARNING, NodeProcess, require_ros2, wait_for

HAND = os.path.join(os.path.dirname(sys.executable), "hand")  # the console script
SIM = "/hand/hand_sim"  # the sim on wheel rclpy (Fast DDS)
PEER_SIM = "/peer/hand_sim"  # the same code on the Jazzy peer's rclpy (Cyclone)
SRC = Path(__file__).resolve().parents[2]  # ros2_ws/src
SIM_ARGS = ["-m", "hand_sim.sim_node", "--ros-args", "-p", "tf_rate:=0.0",
            "-p", "publish_rate:=50.0"]
# verbs of the Jazzy ros2 CLI that take no --no-daemon
_NO_DAEMON_FLAG = {("service", "call"), ("service", "type"), ("topic", "pub"), ("topic", "hz")}


@pytest.fixture(scope="module")
def ros2_env():
    env = require_ros2()
    yield env
    # `ros2 service type` has no --no-daemon: stop the daemon it may have started
    subprocess.run(["ros2", "daemon", "stop"], env=env, capture_output=True, timeout=60)


def _started(proc: NodeProcess) -> NodeProcess:
    assert wait_for(lambda: "simulating" in proc.output or proc.proc.poll() is not None,
                    90), proc.output
    assert proc.proc.poll() is None, proc.output
    return proc


@pytest.fixture(scope="module")
def sim(ros2_env):
    """The product's sim node on wheel rclpy, in this (Fast DDS) environment."""
    with NodeProcess([sys.executable, *SIM_ARGS]) as proc:
        yield _started(proc)
    assert "Traceback" not in proc.output, proc.output


@pytest.fixture(scope="module")
def peer_sim(ros2_env):
    """The same sim the system-ROS way: the Jazzy peer's python and rclpy (Cyclone), our
    packages from the source tree, in namespace /peer."""
    path = os.pathsep.join([str(SRC / p) for p in ("hand_sim", "hand_description",
                                                   "hand_runtime")]
                           + [ros2_env.get("PYTHONPATH", "")])
    with NodeProcess(["python", *SIM_ARGS, "-r", "__ns:=/peer"],
                     env={**ros2_env, "PYTHONPATH": path}) as proc:
        yield _started(proc)
    assert "Traceback" not in proc.output, proc.output


def _run(env, *argv, timeout=60):
    done = subprocess.run(list(argv), env=env, capture_output=True, text=True, timeout=timeout)
    out = done.stdout + done.stderr
    assert PARSE_WARNING not in out, out
    return done.returncode, out


def ros2(env, *args, timeout=90):
    """`ros2 <command> <verb> ...` of the Jazzy peer, without its daemon where it can."""
    flag = [] if tuple(args[:2]) in _NO_DAEMON_FLAG else ["--no-daemon"]
    return _run(env, "ros2", *args[:2], *flag, *args[2:], timeout=timeout)


def hand(*args, timeout=60):
    return _run(None, HAND, *args, timeout=timeout)


def test_ros2_lists_and_echoes_the_sim(ros2_env, sim):
    """ros2 topic list -t, node list and topic echo (Cyclone) see the sim (Fast DDS)."""
    assert wait_for(lambda: "/hand/joint_states [sensor_msgs/msg/JointState]" in
                    ros2(ros2_env, "topic", "list", "-t", "--spin-time", "3")[1], 60)
    assert wait_for(lambda: SIM in ros2(ros2_env, "node", "list", "--spin-time", "3")[1]
                    .splitlines(), 60)
    rc, out = ros2(ros2_env, "topic", "echo", "/hand/joint_states",
                   "sensor_msgs/msg/JointState", "--once", "--field", "name")
    assert rc == 0 and "'index_mcp'" in out and "'forearm_roll'" in out, out


def test_ros2_topic_hz_measures_the_sim(ros2_env, sim):
    """ros2 topic hz (Cyclone) sees the sim's joint states at its 50 Hz publish rate (a
    wide band: the tool across vendors, not a benchmark)."""
    proc = subprocess.Popen(["ros2", "topic", "hz", "/hand/joint_states"], env=ros2_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        out, _ = proc.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)  # ros2 topic hz runs until Ctrl-C
        out, _ = proc.communicate(timeout=20)
    rates = [float(r) for r in re.findall(r"average rate: ([\d.]+)", out)]
    assert rates and 20 < rates[-1] < 80, out


def test_ros2_topic_pub_estops_the_sim(ros2_env, sim):
    """A latched estop from ros2 topic pub (Cyclone) reaches the sim, and so does the
    release."""
    for data, said in (("true", "ESTOP: servos limp"), ("false", "estop released")):
        rc, out = ros2(ros2_env, "topic", "pub", "/hand/estop", "std_msgs/msg/Bool",
                       f"{{data: {data}}}", "--once", "-w", "1",
                       "--qos-durability", "transient_local", "--qos-reliability", "reliable")
        assert rc == 0, out
        assert wait_for(lambda: said in sim.output, 20), sim.output


def test_hand_node_info_says_what_ros2_node_info_says(ros2_env, sim):
    """hand node info lists the sim's endpoints as ros2 node info (across vendors) does."""
    answers = []  # ros2 node info's own discovery wait can be too short: ask again
    assert wait_for(lambda: answers.append(ros2(ros2_env, "node", "info", SIM, "--spin-time",
                                                "3")) or answers[-1][0] == 0, 60)
    theirs = answers[-1][1]
    rc, ours = hand("node", "info", SIM)
    assert rc == 0, ours
    assert ours.strip() == theirs.strip()


def test_hand_topic_pub_reaches_ros2_topic_echo(ros2_env):
    """hand topic pub --once, started after ros2 topic echo, reaches it across vendors (a
    reliable reader, as a recorder's: ros2 topic echo with no publisher yet reads best
    effort, which a one-shot sample can pass by while that reader still matches)."""
    with NodeProcess(["ros2", "topic", "echo", "/cli_interop/flag", "std_msgs/msg/Bool",
                      "--once", "--no-daemon", "--qos-reliability", "reliable"],
                     env=ros2_env) as echo:
        rc, out = hand("topic", "pub", "/cli_interop/flag", "std_msgs/msg/Bool",
                       "{data: true}", "--once")
        assert rc == 0, out
        assert wait_for(lambda: "data: true" in echo.output, 20), echo.output


def test_ros2_topic_pub_reaches_hand_topic_echo(ros2_env):
    """ros2 topic pub --once reaches hand topic echo across vendors."""
    with NodeProcess([HAND, "topic", "echo", "/cli_interop/text", "std_msgs/msg/String",
                      "--once"]) as echo:
        rc, out = ros2(ros2_env, "topic", "pub", "/cli_interop/text", "std_msgs/msg/String",
                       "{data: hello}", "--once", "-w", "1")
        assert rc == 0, out
        assert wait_for(lambda: "data: hello" in echo.output, 20), echo.output


def test_ros2_calls_the_sims_service_and_hand_does_the_same(ros2_env, sim, peer_sim):
    """ros2 service call resets the sim (on Cyclone); hand service call and type do the
    same to the wheel sim and say what ros2 says."""
    rc, out = ros2(ros2_env, "service", "call", "/peer/sim/reset", "std_srvs/srv/Trigger")
    assert rc == 0 and "success=True" in out, out
    assert "message='simulation reset to its initial state'" in out, out
    rc, ours = hand("service", "call", "/hand/sim/reset", "std_srvs/srv/Trigger")
    assert rc == 0 and "success: true" in ours
    assert "message: simulation reset to its initial state" in ours, ours
    rc, theirs = ros2(ros2_env, "service", "type", "/peer/sim/reset")
    assert rc == 0 and hand("service", "type", "/hand/sim/reset")[1] == theirs


def test_ros2_sets_parameters_hand_sets_the_same(ros2_env, sim, peer_sim):
    """ros2 param set/get change and read the sim's real_time_factor; hand param does the
    same to the wheel sim with the same words."""
    for value in ("0.5", "1.0"):
        rc, theirs = ros2(ros2_env, "param", "set", PEER_SIM, "real_time_factor", value)
        assert rc == 0 and theirs.strip() == "Set parameter successful", theirs
        rc, ours = hand("param", "set", SIM, "real_time_factor", value, "--timeout", "20")
        assert rc == 0 and ours.strip() == theirs.strip(), ours
        rc, theirs = ros2(ros2_env, "param", "get", PEER_SIM, "real_time_factor")
        assert rc == 0 and theirs.strip() == f"Double value is: {value}", theirs
        rc, ours = hand("param", "get", SIM, "real_time_factor", "--timeout", "20")
        assert rc == 0 and ours.strip() == theirs.strip(), ours


def test_read_only_parameters_and_dump_read_alike_on_hand_and_ros2(ros2_env, sim, peer_sim):
    """describe, a refused set of a read-only parameter and dump: hand prints what ros2
    param prints (hand exits 1 on the refusal, ros2 0)."""
    for name, value in (("scene", "box"), ("physics_rate", "500.0")):
        rc, theirs = ros2(ros2_env, "param", "describe", PEER_SIM, name)
        assert rc == 0 and "Read only: true" in theirs, theirs
        rc, ours = hand("param", "describe", SIM, name, "--timeout", "20")
        assert rc == 0 and ours.strip() == theirs.strip(), ours
        _, theirs = ros2(ros2_env, "param", "set", PEER_SIM, name, value)
        rc, ours = hand("param", "set", SIM, name, value, "--timeout", "20")
        assert rc == 1
        assert ours.strip() == theirs.strip() == (
            f"Setting parameter failed: Trying to set a read-only parameter: {name}.")
    _, theirs = ros2(ros2_env, "param", "dump", PEER_SIM)
    rc, ours = hand("param", "dump", SIM, "--timeout", "20")
    assert rc == 0 and ours.strip() == theirs.strip().replace(f"{PEER_SIM}:", f"{SIM}:"), \
        (ours, theirs)

"""System tests of sim.launch.yaml under `hand launch`: one launched system (sim,
controller, recorder) shared by the tests in the order they are written: steady state,
estop from `hand topic pub`, a killed and restarted controller. Plus fast failures of bad
launch files and arguments, which start nothing."""

from __future__ import annotations

import os
import signal
import subprocess
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from hand_runtime.testing import NodeProcess, wait_for
from launch_system import HAND, Probe, started_pid

JS = "sensor_msgs/msg/JointState"
CONFIG = Path(__file__).resolve().parents[1] / "ros2_ws/src/hand_bringup/config"
ESTOP_LIMIT_S = 0.050  # issue 14: estop stops actuator commands within 50 ms


@pytest.fixture(scope="module")
def bag_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("sim_launch") / "bag"


@pytest.fixture(scope="module")
def probe():
    probe = Probe("launch_system_probe")
    for topic in ("/hand/joint_states", "/hand/controller/state", "/hand/actuator_commands"):
        probe.watch(topic, JS)
    probe.watch("/hand/estop", "std_msgs/msg/Bool", keep=True)
    yield probe.start()
    probe.close()


@pytest.fixture(scope="module")
def system(probe, bag_dir):
    with NodeProcess([HAND, "launch", "hand_bringup", "sim.launch.yaml",
                      f"bag:={bag_dir}"]) as launch:
        ok = wait_for(lambda: len(probe.times("/hand/actuator_commands")) > 50
                      and len(probe.times("/hand/joint_states")) > 50
                      or launch.proc.poll() is not None, 90)
        assert ok and launch.proc.poll() is None, launch.output[-4000:]
        yield launch
        launch.stop(timeout=20)  # exits 1: a test SIGKILLed its controller
    assert "Traceback" not in launch.output, launch.output[-4000:]
    for label in ("hand_sim", "hand_bag_recorder"):  # the others stopped cleanly on SIGINT
        assert f"[launch] {label} exited with code 0" in launch.output, launch.output[-4000:]
    # The recorder closed its bag on the way down: a rosbag2 directory a second reader opens.
    from rosbags.rosbag2 import Reader
    with Reader(bag_dir) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
    assert topics.get("/hand/joint_states", 0) > 100, topics
    assert topics.get("/hand/actuator_commands", 0) > 100, topics


def _hand(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([HAND, *args], capture_output=True, text=True, timeout=timeout)


def test_sim_launch_reaches_steady_state(system, probe):
    """Joint states and the controller's state keep flowing; the rates are
    printed, not judged (250 Hz each on a quiet machine; a loaded one slows them, which is
    bench/control_cycle.py's business), but neither stalls for a second."""
    start = time.monotonic()
    assert wait_for(lambda: time.monotonic() > start + 2.0
                    and len(probe.times("/hand/joint_states", start)) > 50
                    and len(probe.times("/hand/controller/state", start)) > 50, 30)
    elapsed = time.monotonic() - start
    for topic in ("/hand/joint_states", "/hand/controller/state"):
        times = probe.times(topic, start)
        print(f"{topic}: {len(times) / elapsed:.0f} Hz over {elapsed:.1f} s")
        assert max(np.diff([start, *times])) < 1.0, f"{topic} stalled"
    assert system.proc.poll() is None
    for label in ("hand_sim", "hand_control", "hand_bag_recorder"):
        assert started_pid(system.output, label), system.output[-3000:]


def _estop_stops_actuator_commands_within_50ms(system, probe, *qos: str) -> None:
    assert len(probe.times("/hand/actuator_commands", time.monotonic() - 0.5)) > 10
    before = time.monotonic()
    done = _hand("topic", "pub", "--once", *qos, "/hand/estop", "std_msgs/msg/Bool",
                 "{data: true}")
    try:
        assert done.returncode == 0, done.stdout + done.stderr
        assert wait_for(lambda: any(m.data for m in probe.messages("/hand/estop", before)), 10)
        sent = next(s for s, m in zip(probe.sources("/hand/estop", before),
                                      probe.messages("/hand/estop", before)) if m.data)
        time.sleep(1.5)  # long enough that a controller ignoring the estop would show it
        # Judged by when each was published (the writers' source stamps, one wall clock):
        # when they reach the probe also counts the probe's own lag and any retransmission.
        last = max(probe.sources("/hand/actuator_commands", before), default=sent)
        print(f"estop: last actuator command published {1e3 * (last - sent):.1f} ms after "
              "the estop")
        assert last - sent <= ESTOP_LIMIT_S, (last - sent)
        assert "ESTOP" in system.output
    finally:  # released even when it failed: the tests after it need a running controller
        # Released, the controller commands again (holding the posture).
        released = time.monotonic()
        done = _hand("topic", "pub", "--once", *qos, "/hand/estop", "std_msgs/msg/Bool",
                     "{data: false}")
    assert done.returncode == 0, done.stdout + done.stderr
    assert wait_for(lambda: len(probe.times("/hand/actuator_commands", released)) > 10, 20)


def test_latched_estop_from_hand_topic_pub_stops_actuator_commands_within_50ms(system, probe):
    _estop_stops_actuator_commands_within_50ms(system, probe,
                                               "--qos-durability", "transient_local")


def test_estop_from_plain_hand_topic_pub_stops_actuator_commands_within_50ms(system, probe):
    _estop_stops_actuator_commands_within_50ms(system, probe)


def test_after_a_sim_reset_the_controller_drives_the_sim_again(system, probe):
    # Sim time goes back to 0 while the controller's commands stamped on the old timeline
    # are in flight: the sim must not let those hold its stamp order ahead (it would then
    # refuse every new command until sim time caught up).
    mark = len(system.output)
    done = _hand("service", "call", "/hand/sim/reset", "std_srvs/srv/Trigger")
    assert done.returncode == 0 and "success: true" in done.stdout, \
        done.stdout + done.stderr
    time.sleep(2.5)  # the sim's refusals are logged once a second while they last
    after = system.output[mark:]
    assert "out of order" not in after, after[-3000:]
    assert len(probe.times("/hand/actuator_commands", time.monotonic() - 0.5)) > 10


def test_killed_controller_leaves_the_sim_running_and_a_new_one_takes_over(system, probe):
    """A SIGKILLed controller stops the commands but not the sim or the launch; a controller
    started by hand then drives the same sim."""
    pid = started_pid(system.output, "hand_control")
    os.kill(pid, signal.SIGKILL)
    assert wait_for(lambda: "[launch] hand_control exited with code" in system.output, 10)
    quiet = time.monotonic() + 0.3  # what was in flight has arrived
    # the sim runs on: 40 joint states (0.16 s at 250 Hz), over at least a second of wall
    # time in which nobody commands; waited for, as a loaded machine delays them
    assert wait_for(lambda: time.monotonic() > quiet + 1.0
                    and len(probe.times("/hand/joint_states", quiet)) > 40, 20), \
        f"{len(probe.times('/hand/joint_states', quiet))} joint states after the kill"
    assert probe.times("/hand/actuator_commands", quiet) == []  # nobody commands now
    assert system.proc.poll() is None  # and so does the launch, as with ros2 launch
    restarted = time.monotonic()
    with NodeProcess([HAND, "run", "hand_control", "controller_node", "--ros-args",
                      "--params-file", str(CONFIG / "controller.yaml")]) as controller:
        ok = wait_for(lambda: len(probe.times("/hand/actuator_commands", restarted)) > 50
                      and len(probe.times("/hand/controller/state", restarted)) > 50, 60)
        assert ok, controller.output[-3000:]
        assert len(probe.times("/hand/joint_states", restarted)) > 50
    assert "Traceback" not in controller.output, controller.output


# -- failing fast: nothing starts -------------------------------------------------------

def _fails_fast(*args: str) -> str:
    started = time.monotonic()
    done = _hand("launch", *args, timeout=30)
    assert done.returncode != 0, done.stdout + done.stderr
    assert time.monotonic() - started < 15
    assert "started with pid" not in done.stderr and "Traceback" not in done.stderr
    return done.stderr


def test_missing_package_fails_fast_with_a_clear_message(tmp_path):
    path = tmp_path / "bad.launch.yaml"
    path.write_text(textwrap.dedent("""
        launch:
          - node: {pkg: hand_sim, exec: sim_node}
          - node: {pkg: no_such_package, exec: some_node}
        """))
    assert "package 'no_such_package' not found" in _fails_fast(str(path))
    path.write_text("launch:\n  - node: {pkg: hand_sim, exec: no_such_node}\n")
    assert "no_such_node" in _fails_fast(str(path))
    path.write_text("launch:\n  - include: {file: $(find-pkg-share nope_pkg)/x.launch.yaml}\n")
    assert "nope_pkg" in _fails_fast(str(path))


def test_bad_launch_arguments_fail_fast_with_a_clear_message():
    err = _fails_fast("hand_bringup", "sim.launch.yaml", "record:=maybe")
    assert "$(var record) is 'maybe', expected true, false, 1 or 0" in err
    err = _fails_fast("hand_bringup", "sim.launch.yaml", "scnee:=sphere")
    assert "unknown launch argument 'scnee'" in err and "scene" in err
    err = _fails_fast("hand_bringup", "replay.launch.yaml")
    assert "launch argument 'bag' is required" in err and "pass bag:=<value>" in err
    err = _fails_fast("hand_bringup", "no_such.launch.yaml")
    assert "file 'no_such.launch.yaml' not found in package 'hand_bringup'" in err


@pytest.mark.parametrize("file, args, nodes", [
    ("sim.launch.yaml", ["record:=false"], {"hand_sim", "hand_control"}),
    ("sim.launch.yaml", [], {"hand_sim", "hand_control", "hand_bag_recorder"}),
    ("capture.launch.yaml", ["grasp:=precision"],
     {"demonstrator", "hand_capture", "hand_sim", "hand_control", "hand_bag_recorder"}),
    ("capture.launch.yaml", ["demonstrator:=false", "sim:=false"], {"hand_capture"}),
    ("hardware.launch.yaml", ["emulated:=true", "record:=false"],
     {"hand_servo_emulator", "hand_servo_bridge", "hand_control"}),
    ("hardware.launch.yaml", [], {"hand_servo_bridge", "hand_control", "hand_bag_recorder"}),
    ("replay.launch.yaml", ["bag:=/tmp/b"], {"hand_bag_player", "hand_sim", "hand_control"}),
    ("replay.launch.yaml", ["bag:=/tmp/b", "drive:=false"], {"hand_bag_player"}),
])
def test_launch_files_start_the_nodes_their_arguments_select(file, args, nodes):
    done = _hand("launch", "-p", "hand_bringup", file, *args)
    assert done.returncode == 0, done.stderr
    started = {line.split(":", 1)[0] for line in done.stdout.splitlines()}
    assert started == nodes


def test_launch_argument_values_reach_the_node_command_lines():
    done = _hand("launch", "-p", "hand_bringup", "capture.launch.yaml", "grasp:=pinch",
                 "scene:=sphere", "use_sim_time:=false", "bag:=/tmp/x")
    assert done.returncode == 0, done.stderr
    lines = dict(line.split(": ", 1) for line in done.stdout.splitlines())
    assert "-p grasp:=pinch" in lines["demonstrator"]
    assert "-p retarget:=true" in lines["hand_capture"]
    assert "-p scene:=sphere" in lines["hand_sim"]
    assert "-p use_sim_time:=false" in lines["hand_control"]
    assert "-p output:=/tmp/x" in lines["hand_bag_recorder"]
    # each value comes after its node's params file, so it overrides the file (rcl order)
    assert lines["hand_sim"].index("sim.yaml") < lines["hand_sim"].index("scene:=sphere")

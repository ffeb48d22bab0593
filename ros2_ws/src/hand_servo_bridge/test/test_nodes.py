"""Emulator and bridge in separate processes, over a real python-can interface (slcan on a
pseudo-terminal), watched by a probe node over real DDS on loopback."""

import os
import signal
import sys
import tempfile
import time

import numpy as np
import pytest

import hand_runtime as rt
from hand_description import load_hand
from hand_runtime.testing import NodeProcess, spin_until
from hand_servo_bridge.servo_map import load_servo_map

HAND = load_hand("pupin")
JS = rt.msg_type("sensor_msgs/msg/JointState")
String = rt.msg_type("std_msgs/msg/String")
Bool = rt.msg_type("std_msgs/msg/Bool")
Diag = rt.msg_type("diagnostic_msgs/msg/DiagnosticArray")
N = len(HAND.servo_names)


class Probe:
    def __init__(self, node):
        self.node = node
        self.latest = {}
        self.history = {}
        self.diag = {}
        for topic in ("/hand/joint_states", "/hand/tendon_forces", "/hand/actuator_states",
                      "/hand/emulator/joint_states", "/hand/emulator/tendon_forces",
                      "/hand/emulator/actuator_states"):
            node.create_subscription(JS, topic, self._store(topic), 20)
        node.create_subscription(Diag, "/diagnostics", self._on_diag, 50)
        self.commands = node.create_publisher(JS, "/hand/actuator_commands", 10)
        self.faults = node.create_publisher(String, "/hand/emulator/fault", 10)
        self.estop = node.create_publisher(Bool, "/hand/estop", rt.qos_profile_latched)

    def _store(self, topic):
        def callback(msg):
            self.latest[topic] = msg
            self.history.setdefault(topic, []).append(msg)
            del self.history[topic][:-100]
        return callback

    def at_same_time(self, topic, truth_topic):
        """The latest `topic` message and the `truth_topic` message stamped nearest to it
        (both nodes stamp with this machine's clock): compare like with like."""
        def stamp(m):
            return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
        est = self.latest[topic]
        truth = min(self.history[truth_topic], key=lambda m: abs(stamp(m) - stamp(est)))
        return est, truth

    def _on_diag(self, msg):
        for status in msg.status:
            self.diag[status.name] = status

    def spin(self, seconds, until=lambda: False):
        return spin_until(self.node, until, seconds)

    def command(self, values):
        self.commands.publish(JS(name=list(HAND.servo_names),
                                 position=np.asarray(values, dtype=float)))

    def drive(self, values, seconds, until=lambda: False):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.command(values)
            if self.spin(0.05, until):
                return True
        return False

    def fault(self, text):
        self.faults.publish(String(data=text))

    def bridge_levels(self):
        return {name.split(": ", 1)[1]: s.level for name, s in self.diag.items()
                if name.startswith("hand_servo_bridge: ") and name.endswith("_servo")}

    def errors(self):
        """{servo: why} for every status not OK: shown when an assertion fails."""
        return {name: s.message for name, s in self.diag.items() if s.level != 0}

    def emulator_modes(self):
        return {name.split(": ", 1)[1]: s.message for name, s in self.diag.items()
                if name.startswith("hand_servo_emulator: ")}


@pytest.fixture
def hardware():
    link = os.path.join(tempfile.mkdtemp(prefix="hand_servo_"), "can0")
    emulator = NodeProcess.module("hand_servo_bridge.emulator_node", "--ros-args",
                                  "-p", f"link:={link}", "-p", "thermal_time_constant:=0.5")
    with emulator:
        deadline = time.monotonic() + 30
        while not os.path.exists(link) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert os.path.exists(link), emulator.output
        bridge = NodeProcess.module("hand_servo_bridge.bridge_node", "--ros-args",
                                    "-p", "can_interface:=slcan", "-p", f"can_channel:={link}",
                                    "-p", "link_timeout:=0.2", "-p", "diagnostics_period:=0.2")
        with bridge:
            yield emulator, bridge


def pretension(index_mcp):
    values = np.zeros(N)
    values[:20] = 0.3
    values[HAND.servo_names.index("index_mcp_servo")] = index_mcp
    return values


def test_bridge_over_slcan_matches_emulator_truth_and_survives_faults(rt_node, hardware):
    emulator, bridge = hardware
    probe = Probe(rt_node)
    topics = ("/hand/joint_states", "/hand/tendon_forces", "/hand/actuator_states",
              "/hand/emulator/joint_states")
    assert probe.spin(40, lambda: all(t in probe.latest for t in topics)), \
        emulator.output + bridge.output
    # The same names as hand_sim (hand_description's orders).
    assert list(probe.latest["/hand/joint_states"].name) == HAND.joint_names
    assert list(probe.latest["/hand/tendon_forces"].name) == HAND.tendon_names
    assert list(probe.latest["/hand/actuator_states"].name) == HAND.servo_names

    # An index-finger drum step settles; estimates match the emulator's MuJoCo truth.
    mcp = HAND.joint_names.index("index_mcp")
    probe.drive(pretension(0.3), 1.5)
    probe.drive(pretension(0.9), 4.0)
    est, truth = probe.at_same_time("/hand/joint_states", "/hand/emulator/joint_states")
    assert truth.position[mcp] > 0.3, "the step did not move the finger"
    speed = abs(truth.velocity[mcp])
    assert speed < 0.05, "the finger did not settle"
    assert np.abs(np.array(est.position) - np.array(truth.position)).max() < 0.05
    est_f, true_f = probe.at_same_time("/hand/tendon_forces", "/hand/emulator/tendon_forces")
    f_true, f_est = np.array(true_f.effort), np.array(est_f.effort)
    taut = f_true > 1.0
    assert taut.sum() >= 15
    assert (np.abs(f_est[taut] - f_true[taut]) / f_true[taut]).max() < 0.15
    drum = HAND.servo_names.index("index_mcp_servo")
    assert probe.latest["/hand/actuator_states"].position[drum] == pytest.approx(
        probe.latest["/hand/emulator/actuator_states"].position[drum], abs=0.01)

    def all_levels(ok):
        return lambda: len(probe.bridge_levels()) == N and all(
            ok(v) for v in probe.bridge_levels().values())

    # A mute servo: reported in error, the rest carry on, recovered when it answers.
    probe.fault("mute index_pip_servo")
    assert probe.drive(pretension(0.9), 5, lambda: probe.bridge_levels().get(
        "index_pip_servo") == 2), bridge.output
    assert sum(v == 2 for v in probe.bridge_levels().values()) == 1, probe.errors()
    probe.fault("unmute index_pip_servo")
    assert probe.drive(pretension(0.9), 10, lambda: probe.bridge_levels().get(
        "index_pip_servo", 2) < 2)

    # Dropped and corrupt replies: warnings, never a crash; gone when the fault ends.
    probe.fault("drop 0.1")
    probe.fault("corrupt 0.1")
    assert probe.drive(pretension(0.9), 5, lambda: any(
        v == 1 for v in probe.bridge_levels().values()))
    probe.fault("clear")
    assert probe.drive(pretension(0.9), 20, all_levels(lambda v: v == 0)), probe.bridge_levels()

    # Over-temperature cut-off: reported, and the servo is re-enabled once cool.
    probe.fault("overheat middle_mcp_servo 100")
    assert probe.drive(pretension(0.9), 5, lambda: probe.bridge_levels().get(
        "middle_mcp_servo") == 2)
    assert probe.drive(pretension(0.9), 15, lambda: probe.bridge_levels().get(
        "middle_mcp_servo") == 0 and probe.emulator_modes().get("middle_mcp_servo") == "on")

    # The gateway disappears and comes back.
    probe.fault("gateway off")
    assert probe.drive(pretension(0.9), 5, all_levels(lambda v: v == 2))
    probe.fault("gateway on")
    assert probe.drive(pretension(0.9), 15, all_levels(lambda v: v == 0))
    # logged once per segment when it came back, with how long it was silent
    segments = len({m.segment for m in load_servo_map().servos})
    assert probe.spin(2, lambda: bridge.output.count("answers again after") == segments), \
        bridge.output[-3000:]
    assert bridge.output.count("link lost") == segments, bridge.output[-3000:]

    # The adapter is unplugged (the tty vanishes) and plugged in again: no restart.
    probe.fault("unplug 1.0")
    assert probe.drive(pretension(0.9), 5, lambda: probe.diag.get(
        "hand_servo_bridge: bus") is not None and probe.diag["hand_servo_bridge: bus"].level == 2)
    assert probe.drive(pretension(0.9), 20, lambda: probe.diag[
        "hand_servo_bridge: bus"].level == 0 and all_levels(lambda v: v == 0)())
    assert bridge.output.count("servo bus back after") == 1, bridge.output[-3000:]

    # Bad commands are refused with a warning, never a crash or a command past a limit.
    probe.commands.publish(JS(name=["no_such_servo"], position=[1.0]))
    probe.commands.publish(JS(name=["index_mcp_servo"], position=[float("nan")]))
    probe.commands.publish(JS(name=["index_mcp_servo", "index_pip_servo"], position=[1.0]))
    probe.spin(0.5)
    assert "ignoring actuator_commands" in bridge.output

    # estop: every servo's torque off.
    probe.estop.publish(Bool(data=True))
    assert probe.spin(5, lambda: len(probe.emulator_modes()) == N and set(
        probe.emulator_modes().values()) == {"off"}), probe.emulator_modes()
    assert "Traceback" not in bridge.output + emulator.output


@pytest.mark.parametrize("module, param, message", [
    ("bridge_node", "transport:=carrier_pigeon", "transport must be can or serial"),
    ("bridge_node", "estop_mode:=maybe", "estop_mode must be"),
    ("bridge_node", "servo_map:=/no/such/map.yaml", "cannot read servo map"),
    ("emulator_node", "serve:=udp", "serve must be slcan, socketcand or bus"),
])
def test_bad_parameters_are_one_line_errors(module, param, message):
    proc = NodeProcess.module(f"hand_servo_bridge.{module}", "--ros-args", "-p", param)
    with proc:
        deadline = time.monotonic() + 30
        while proc.proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
    assert proc.proc.returncode == 2, proc.output
    assert message in proc.output and "Traceback" not in proc.output


def test_bridge_over_rs485_ptys(rt_node):
    """transport serial end to end: the emulator's RS-485 lines on ptys, one per segment."""
    folder = tempfile.mkdtemp(prefix="hand_rs485_")
    link = os.path.join(folder, "line")
    segments = range(6)
    ports = ",".join(f"{link}-segment{s}" for s in segments)
    emulator = NodeProcess.module("hand_servo_bridge.emulator_node", "--ros-args",
                                  "-p", "transport:=serial", "-p", f"link:={link}")
    with emulator:
        deadline = time.monotonic() + 30
        while not all(os.path.exists(f"{link}-segment{s}") for s in segments):
            assert time.monotonic() < deadline, emulator.output
            time.sleep(0.1)
        bridge = NodeProcess.module("hand_servo_bridge.bridge_node", "--ros-args",
                                    "-p", "transport:=serial", "-p", f"serial_ports:={ports}",
                                    "-p", "diagnostics_period:=0.2")
        with bridge:
            probe = Probe(rt_node)
            assert probe.drive(pretension(0.6), 30, lambda: len(probe.bridge_levels()) == N
                               and all(v == 0 for v in probe.bridge_levels().values())
                               and "/hand/emulator/joint_states" in probe.latest), \
                bridge.output + emulator.output
            probe.drive(pretension(0.6), 2.0)
            est, truth = probe.at_same_time("/hand/joint_states", "/hand/emulator/joint_states")
            assert np.abs(np.array(est.position) - np.array(truth.position)).max() < 0.05


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_stopping_hand_run_of_the_emulator_leaves_no_process_and_no_link(rt_node, signum):
    """`hand run hand_servo_bridge emulator_node` stopped (SIGTERM or SIGINT) in the middle
    of an `unplug` fault: the emulator process ends at once, and its pseudo-terminal link
    is gone and stays gone (the pending replug does not bring it back after the exit)."""
    link = os.path.join(tempfile.mkdtemp(prefix="hand_servo_stop_"), "can0")
    run = NodeProcess([sys.executable, "-m", "hand_bringup", "run", "hand_servo_bridge",
                       "emulator_node", "--ros-args", "-p", f"link:={link}"])
    with run:
        deadline = time.monotonic() + 30
        while not os.path.exists(link) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert os.path.exists(link), run.output
        children = [int(c) for c in open(f"/proc/{run.proc.pid}/task/{run.proc.pid}/children")
                    .read().split()]
        assert children, "hand run started no emulator process"
        faults = rt_node.create_publisher(String, "/hand/emulator/fault", 10)
        assert spin_until(rt_node, lambda: faults.publish(String(data="unplug 4")) or
                          "fault: unplug 4" in run.output, 10), run.output
        run.proc.send_signal(signum)
        run.proc.wait(timeout=5)
        assert all(not os.path.exists(f"/proc/{c}") or
                   open(f"/proc/{c}/stat").read().split()[2] == "Z" for c in children), \
            run.output
        time.sleep(5)  # past the replug the unplug asked for
        assert not os.path.lexists(link), os.readlink(link)
        assert "Traceback" not in run.output, run.output

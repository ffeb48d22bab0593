"""Emulator and bridge in separate processes, over a real python-can interface (slcan on a
pseudo-terminal), watched by a probe node over real DDS on loopback."""

import os
import signal
import sys
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String

from hand_description import load_hand
from hand_runtime.estop import LATCHED
from hand_runtime.testing import NodeProcess, spin_until, wait_for
from hand_servo_bridge.servo_map import load_servo_map

HAND = load_hand("pupin")
N = len(HAND.servo_names)
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
# Waits are on conditions; these bound them generously (a loaded 2-core machine is slow,
# never wrong): a test fails only when the condition never comes.
WAIT = 30.0
RECOVER = 60.0


class Probe:
    def __init__(self, node):
        self.node = node
        self.latest = {}
        self.history = {}
        self.diag = {}
        for topic in ("/hand/joint_states", "/hand/tendon_forces", "/hand/actuator_states",
                      "/hand/emulator/joint_states", "/hand/emulator/tendon_forces",
                      "/hand/emulator/actuator_states"):
            node.create_subscription(JointState, topic, self._store(topic), 20)
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 50)
        self.commands = node.create_publisher(JointState, "/hand/actuator_commands", 10)
        self.faults = node.create_publisher(String, "/hand/emulator/fault", 10)
        self.estop = node.create_publisher(Bool, "/hand/estop", LATCHED)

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
        self.commands.publish(JointState(name=list(HAND.servo_names),
                                         position=[float(v) for v in values]))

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
        """{servo: level} as last reported, levels as generated (bytes, b'\\x00' = OK)."""
        return {name.split(": ", 1)[1]: s.level for name, s in self.diag.items()
                if name.startswith("hand_servo_bridge: ") and name.endswith("_servo")}

    def bus_level(self):
        status = self.diag.get("hand_servo_bridge: bus")
        return None if status is None else status.level

    def errors(self):
        """{servo: why} for every status not OK: shown when an assertion fails."""
        return {name: s.message for name, s in self.diag.items() if s.level != OK}

    def emulator_modes(self):
        return {name.split(": ", 1)[1]: s.message for name, s in self.diag.items()
                if name.startswith("hand_servo_emulator: ")}

    def emulator_levels(self):
        return {s.level for name, s in self.diag.items()
                if name.startswith("hand_servo_emulator: ")}


@pytest.fixture
def hardware(tmp_path):
    link = str(tmp_path / "can0")
    emulator = NodeProcess.module("hand_servo_emulator.emulator_node", "--ros-args",
                                  "-p", f"link:={link}", "-p", "thermal_time_constant:=0.5")
    with emulator:
        assert wait_for(lambda: os.path.exists(link), WAIT), emulator.output
        # link_lost_after 2 s, not 0.5: a loaded machine can starve the emulator process for
        # over 0.5 s, a lost link the test did not cause (each fault here is on purpose).
        bridge = NodeProcess.module("hand_servo_bridge.bridge_node", "--ros-args",
                                    "-p", "can_interface:=slcan", "-p", f"can_channel:={link}",
                                    "-p", "link_timeout:=0.2", "-p", "link_lost_after:=2.0",
                                    "-p", "diagnostics_period:=0.2")
        with bridge:
            yield emulator, bridge


def pretension(index_mcp):
    values = np.zeros(N)
    values[:20] = 0.3
    values[HAND.servo_names.index("index_mcp_servo")] = index_mcp
    return values


@pytest.mark.timeout(900)
def test_bridge_over_slcan_matches_emulator_truth_and_survives_faults(rt_node, hardware):
    """Two processes over slcan: estimates on the truth, every fault reported and recovered, estop."""
    # hand_sim's names; a settled index step within 0.05 rad and 15 % of the emulator's
    # truth; each fault at its level and recovered, each recovery logged once; bad commands
    # refused; estop turns every servo off.
    emulator, bridge = hardware
    probe = Probe(rt_node)
    topics = ("/hand/joint_states", "/hand/tendon_forces", "/hand/actuator_states",
              "/hand/emulator/joint_states", "/hand/emulator/actuator_states")
    assert probe.spin(40, lambda: all(t in probe.latest for t in topics)), \
        emulator.output + bridge.output
    # The same names as hand_sim (hand_description's orders).
    assert list(probe.latest["/hand/joint_states"].name) == HAND.joint_names
    assert list(probe.latest["/hand/tendon_forces"].name) == HAND.tendon_names
    assert list(probe.latest["/hand/actuator_states"].name) == HAND.servo_names

    # An index-finger drum step from a pretensioned hand; once the finger has settled the
    # estimates match the emulator's MuJoCo truth (waited for, however slow the machine).
    mcp = HAND.joint_names.index("index_mcp")
    drum = HAND.servo_names.index("index_mcp_servo")
    assert probe.drive(pretension(0.3), RECOVER, lambda: abs(
        probe.latest["/hand/emulator/actuator_states"].position[drum] - 0.3) < 0.02)
    seen = {}

    def settled_on_truth():
        est, truth = probe.at_same_time("/hand/joint_states", "/hand/emulator/joint_states")
        est_f, true_f = probe.at_same_time("/hand/tendon_forces", "/hand/emulator/tendon_forces")
        f_true, f_est = np.array(true_f.effort), np.array(est_f.effort)
        taut = f_true > 1.0
        seen.update(moved=truth.position[mcp], speed=abs(truth.velocity[mcp]), taut=taut.sum(),
                    joints=np.abs(np.array(est.position) - np.array(truth.position)).max(),
                    tensions=(np.abs(f_est[taut] - f_true[taut]) / f_true[taut]).max()
                    if taut.any() else np.inf)
        # at drum 0.3 the joint is at ~0.41 rad; the step takes it to ~1.13 rad
        return (seen["moved"] > 1.0 and seen["speed"] < 0.05 and seen["taut"] >= 15
                and seen["joints"] < 0.05 and seen["tensions"] < 0.15)

    assert probe.drive(pretension(0.9), RECOVER, settled_on_truth), seen
    measured, truth = probe.at_same_time("/hand/actuator_states", "/hand/emulator/actuator_states")
    assert measured.position[drum] == pytest.approx(truth.position[drum], abs=0.01)
    # the emulator's own diagnostics: levels as generated bytes, decoded OK
    assert probe.emulator_levels() == {OK}

    def all_levels(level):
        return lambda: len(probe.bridge_levels()) == N and set(
            probe.bridge_levels().values()) == {level}

    # A mute servo: reported in error, the rest carry on, recovered when it answers.
    probe.fault("mute index_pip_servo")
    assert probe.drive(pretension(0.9), WAIT, lambda: probe.bridge_levels().get(
        "index_pip_servo") == ERROR), bridge.output
    assert sum(v == ERROR for v in probe.bridge_levels().values()) == 1, probe.errors()
    probe.fault("unmute index_pip_servo")
    assert probe.drive(pretension(0.9), RECOVER, lambda: probe.bridge_levels().get(
        "index_pip_servo") in (OK, WARN))

    # Dropped and corrupt replies: warnings, never a crash; gone when the fault ends.
    probe.fault("drop 0.1")
    probe.fault("corrupt 0.1")
    assert probe.drive(pretension(0.9), WAIT, lambda: WARN in probe.bridge_levels().values())
    probe.fault("clear")
    assert probe.drive(pretension(0.9), RECOVER, all_levels(OK)), probe.errors()

    # Over-temperature cut-off: reported, and the servo is re-enabled once cool.
    probe.fault("overheat middle_mcp_servo 100")
    assert probe.drive(pretension(0.9), WAIT, lambda: probe.bridge_levels().get(
        "middle_mcp_servo") == ERROR)
    assert probe.drive(pretension(0.9), RECOVER, lambda: probe.bridge_levels().get(
        "middle_mcp_servo") == OK and probe.emulator_modes().get("middle_mcp_servo") == "on")

    # The gateway disappears and comes back: logged once per segment each way (counted
    # over this outage), the recovery with how long it was silent.
    lost, back = bridge.output.count("link lost"), bridge.output.count("answers again after")
    probe.fault("gateway off")
    assert probe.drive(pretension(0.9), WAIT, all_levels(ERROR)), probe.errors()
    probe.fault("gateway on")
    assert probe.drive(pretension(0.9), RECOVER, all_levels(OK)), probe.errors()
    segments = len({m.segment for m in load_servo_map().servos})
    assert probe.spin(WAIT, lambda: bridge.output.count("answers again after") - back
                      == segments), bridge.output[-3000:]
    assert bridge.output.count("link lost") - lost == segments, bridge.output[-3000:]

    # The adapter is unplugged (the tty vanishes) and plugged in again: no restart.
    reopened = bridge.output.count("servo bus back after")
    probe.fault("unplug 1.0")
    assert probe.drive(pretension(0.9), WAIT, lambda: probe.bus_level() == ERROR)
    assert probe.drive(pretension(0.9), RECOVER, lambda: probe.bus_level() == OK
                       and all_levels(OK)())
    assert bridge.output.count("servo bus back after") - reopened == 1, bridge.output[-3000:]

    # Bad commands are refused with a warning, never a crash or a command past a limit.
    probe.commands.publish(JointState(name=["no_such_servo"], position=[1.0]))
    probe.commands.publish(JointState(name=["index_mcp_servo"], position=[float("nan")]))
    probe.commands.publish(JointState(name=["index_mcp_servo", "index_pip_servo"],
                                      position=[1.0]))
    assert probe.spin(WAIT, lambda: "ignoring actuator_commands" in bridge.output)

    # estop: every servo's torque off.
    probe.estop.publish(Bool(data=True))
    assert probe.spin(WAIT, lambda: len(probe.emulator_modes()) == N and set(
        probe.emulator_modes().values()) == {"off"}), probe.emulator_modes()
    assert "Traceback" not in bridge.output + emulator.output
    assert "bus thread failed" not in bridge.output


@pytest.mark.parametrize("module, param, message", [
    ("hand_servo_bridge.bridge_node", "transport:=carrier_pigeon",
     "transport must be can or serial"),
    ("hand_servo_bridge.bridge_node", "estop_mode:=maybe", "estop_mode must be"),
    ("hand_servo_bridge.bridge_node", "servo_map:=/no/such/map.yaml", "cannot read servo map"),
    ("hand_servo_emulator.emulator_node", "serve:=udp", "serve must be slcan, socketcand or bus"),
])
def test_bad_parameters_are_one_line_errors(module, param, message):
    """A bad parameter ends the node with exit code 2 and one line saying why."""
    proc = NodeProcess.module(module, "--ros-args", "-p", param)
    with proc:
        wait_for(lambda: proc.proc.poll() is not None, WAIT)
    assert proc.proc.returncode == 2, proc.output
    assert message in proc.output and "Traceback" not in proc.output


def test_bridge_over_rs485_ptys(rt_node, tmp_path):
    """transport serial end to end (a pty per segment): every servo OK, estimates on the truth."""
    link = str(tmp_path / "line")
    segments = range(6)
    ports = ",".join(f"{link}-segment{s}" for s in segments)
    emulator = NodeProcess.module("hand_servo_emulator.emulator_node", "--ros-args",
                                  "-p", "transport:=serial", "-p", f"link:={link}")
    with emulator:
        assert wait_for(lambda: all(os.path.exists(f"{link}-segment{s}") for s in segments),
                        WAIT), emulator.output
        bridge = NodeProcess.module("hand_servo_bridge.bridge_node", "--ros-args",
                                    "-p", "transport:=serial", "-p", f"serial_ports:={ports}",
                                    "-p", "diagnostics_period:=0.2")
        with bridge:
            probe = Probe(rt_node)
            assert probe.drive(pretension(0.6), RECOVER, lambda: len(probe.bridge_levels()) == N
                               and set(probe.bridge_levels().values()) == {OK}
                               and "/hand/emulator/joint_states" in probe.latest
                               and "/hand/joint_states" in probe.latest), \
                bridge.output + emulator.output
            error = {}

            def matches_truth():
                est, truth = probe.at_same_time("/hand/joint_states",
                                                "/hand/emulator/joint_states")
                error["joints"] = np.abs(np.array(est.position) - np.array(truth.position)).max()
                return error["joints"] < 0.05

            assert probe.drive(pretension(0.6), RECOVER, matches_truth), error


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_stopping_hand_run_of_the_emulator_leaves_no_process_and_no_link(rt_node, signum,
                                                                           tmp_path):
    """`hand run` of the emulator stopped mid-unplug (SIGTERM/SIGINT) leaves no process and no link."""
    # The emulator process ends at once and the pending replug does not bring the pty link
    # back after the exit.
    link = str(tmp_path / "can0")
    run = NodeProcess([sys.executable, "-m", "hand_bringup", "run", "hand_servo_emulator",
                       "emulator_node", "--ros-args", "-p", f"link:={link}"])
    with run:
        assert wait_for(lambda: os.path.exists(link), WAIT), run.output
        children = [int(c) for c in open(f"/proc/{run.proc.pid}/task/{run.proc.pid}/children")
                    .read().split()]
        assert children, "hand run started no emulator process"
        faults = rt_node.create_publisher(String, "/hand/emulator/fault", 10)
        assert spin_until(rt_node, lambda: faults.publish(String(data="unplug 4")) or
                          "fault: unplug 4" in run.output, WAIT), run.output
        run.proc.send_signal(signum)
        run.proc.wait(timeout=5)
        assert all(not os.path.exists(f"/proc/{c}") or
                   open(f"/proc/{c}/stat").read().split()[2] == "Z" for c in children), \
            run.output
        # Nothing is left to bring the link back: looked at past the replug the unplug
        # asked for (4 s), which a process still alive would have done by then.
        time.sleep(5)
        assert not os.path.lexists(link), os.readlink(link)
        assert "Traceback" not in run.output, run.output
